"""Domain of validity of the analytic methods, checked per point and reported.

* the local thrust-to-gravity ratio eps * u^(alpha-2) = eps r^(2-alpha) must be small
  (the expansion parameter near r; docs/notes/thesis-check.md §4, §8): above local_eps_max(method)
  (0.02 for first/linear, 0.05 for second and semi) a point is flagged; for second, points
  above 0.02 are flagged too because its time of flight is only first-order accurate (semi's
  is second order in the relative sense: one threshold, Settings.local_eps_max_semi);
* the linearized methods (linear, and second with the linearized U0) need e^2 << eps
  (thesis eq. (72)): flagged when e^2 > eps;
* out of the ecliptic (section VII) needs small e or xi of higher order, and psi small
  enough that the (dpsi/dphi)^2 coupling stays negligible (outofplane.psi_domain);
* the analytic escape (f -> 0) ends the domain.
"""
import numpy as np

from ..settings import DEFAULT


class DomainReport:
    """Collects per-point validity masks and one message per reason. The thresholds come
    from `settings` (Settings.local_eps_max: 0.02 for first/linear, 0.05 for second by
    default, chosen so that the measured error of tests/test_first.py and test_second.py
    stays near 10 %)."""

    def __init__(self, settings=DEFAULT):
        self.settings = settings
        self._bad = []        # (indices, bad mask, reason, phi)
        self._notes = []

    def flag(self, reason, phi, bad):
        bad = np.asarray(bad, bool)
        if bad.any():
            self._bad.append((self._idx, bad, reason, np.asarray(phi)))

    def check_arc(self, method, alpha, eps, direction, e0, u, e, escape, phi, idx, psi_check=None):
        """Flag the points `idx` (indices into the output grid; global phi `phi`) of one arc;
        psi_check: (ok, reason) of outofplane.psi_domain for arcs with normal thrust."""
        self._idx = np.asarray(idx)
        u = np.asarray(u, float)
        with np.errstate(invalid="ignore", divide="ignore"):
            loc = eps * u ** (alpha - 2.0)
        lim = self.settings.local_eps_max(method)
        self.flag(f"local thrust/gravity ratio eps*r^(2-alpha) exceeds {lim} for --method {method} "
                  "(column eps_local); the expansion is not accurate there",
                  phi, ~(loc <= lim))
        if method == "second":
            # r is second order, but the time of flight is only first order (T0/eps + tau1 has
            # an O(eps) absolute error that grows with the slow time: docs/notes/thesis-check.md §6; Fig. 8
            # at eps = 0.05: 7-11 % in t while r is within 2-4 %)
            lim_t = self.settings.local_eps_max("first")
            self.flag(f"time of flight: eps*r^(2-alpha) exceeds {lim_t}; t is first-order accurate "
                      "(r is second-order up to " + f"{lim})", phi, (loc > lim_t) & (loc <= lim))
        e = np.asarray(e, float)
        if method == "linear":
            self.flag(f"eccentricity too large for the linearized method: e^2 > eps "
                      f"(e up to {np.nanmax(e):.3g}, eps = {eps:.3g}; thesis eq. (72) needs e^2 << eps); "
                      "use --method first", phi, e * e > eps)
        if psi_check is not None and not psi_check[0]:
            self.flag(f"out of the ecliptic (section VII): {psi_check[1]}", phi, np.ones(len(phi), bool))
        self.flag("analytic escape (f -> 0) before this point", phi, np.asarray(escape, bool))
        if e0 * e0 > eps and method not in ("semi", "semi3"):     # semi's time is right at every e (analytic/semi.py)
            # docs/notes/thesis-check.md §6.2: at finite e the time carries an O(e) absolute error (a few
            # T1 at e0 ~ 0.1-0.3, i.e. O(eps) relative); r is unaffected: a note, not a flag
            self.note(f"e0^2 > eps: the time of flight carries an O(e) absolute error "
                      f"(about {e0:.2g} x a few T1; relative O(eps)); r is not affected")

    def note(self, message):
        """A warning that does not invalidate points."""
        if message not in self._notes:
            self._notes.append(message)

    def valid_mask(self, n):
        bad = np.zeros(n, bool)
        for idx, b, _, _ in self._bad:
            bad[idx[b]] = True
        return ~bad

    def messages(self, keep=None):
        """One line per reason, for the flagged points that are kept in the output."""
        first = {}
        for idx, b, why, phi in self._bad:
            m = b if keep is None else b & keep[idx]
            if m.any():
                first[why] = min(first.get(why, np.inf), float(phi[m][0]))
        return [f"{why} (from phi = {p:.4g})" for why, p in first.items()] + list(self._notes)
