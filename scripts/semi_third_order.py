"""What THIRD-order averaging buys over --method semi (issue 10): the slow spectral provider at
order 3 (semi_tables.Spectral(alpha, N, order=3)) in the same scheme, against semi (order 2).

Near-identity transformation to one more order (derivation in the issue-10 report):

    x = y + eps w1 + eps^2 w2,   y' = eps G1 + eps^2 G2 + eps^3 G3
    w2 = A[DF.w1 - A[DF.G1]]   (Dw1.G1 = A[DF.G1]),   G3 = <DF.w2 + 1/2 D2F[w1, w1]>
    t = T + v0 + eps v1 + eps^2 v2,   T' = H0 + eps H1 + eps^2 H2
    H2 = <DG.w2 + 1/2 D2G[w1, w1]>,   v2 = A[DG.w2 + 1/2 D2G[w1, w1] - A[DG.G2] - Dv1.G1]

First directional derivatives by complex step, second ones by the 45-degree complex step
Im[g(y + h e^(i pi/4) v) + g(y - h e^(i pi/4) v)]/h^2 (no cancellation of the O(h^2) term), Dv1.G1 by a
central difference. Expected: r O(eps^3), absolute t O(eps^2).

    python scripts/semi_third_order.py            # errors of semi and of the prototype, eps = 0.05 .. 0.0125
"""
import numpy as np

from astral.analytic import semi_tables as ST
from astral.analytic.semi import arc_semi
from astral.core.elements import state_from_elements
from astral.problem import Direction, State, single_arc
from astral.propagate import numeric


def main():
    for alpha, e0, ang, tau in ((2.0, 0.0, 0.0, 0.6), (2.0, 0.3, 30.0, 0.6), (1.4, 0.1, 30.0, 0.5), (2.6, 0.5, 0.0, 0.3)):
        print(f"alpha {alpha} e0 {e0} beta {ang} tau {tau}")
        for eps in (0.05, 0.025, 0.0125):
            u0, du0, k0 = state_from_elements(1.0, e0, np.pi / 3)
            d = Direction.from_angles(ang)
            pe = tau / eps
            phi = np.linspace(0.0, pe, int(4 * pe) + 2)
            tr = numeric.propagate(single_arc(alpha, eps, d, State(u0, du0, k0), pe), phi=phi)
            out = []
            for name, kw in (("semi", {}), ("third", dict(provider=ST.Spectral(alpha, 64, order=3), iterations=3, n_steps=8))):
                s = arc_semi(alpha, eps, d.eta, d.zeta, u0, du0, k0, phi, **kw)
                er = np.max(np.abs(1 / s.u - tr.r) * tr.u)
                et = np.max(np.abs(s.t - tr.t)) / tr.t[-1]
                out.append(f"{name}: r {er:.2e} t/t_end {et:.2e}")
            print(f"  eps {eps}: " + " | ".join(out), flush=True)


if __name__ == "__main__":
    main()
