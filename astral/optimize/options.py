"""Tuning constants of the optimizer (immutable; each states where its value comes from)."""

N_FIRST = 24          # RK6 steps of the `first` slow solution inside the NLP (numpy path too)
N_SEMI = 6           # DOP853 steps of the `semi` slow solution inside the NLP: tau <= 0.6 at its
                     # 0.1 step (analytic.semi.H_TAU); the grids integrate a last thrust arc's lengths
                     # along one trajectory instead, a step from point to point (arc_semi(along=True):
                     # the same model, more accurate there; the same optima, tests/test_semi.py)
N_SEMI_COARSE = 3    # ... and the search's coarse steps (optimize.tiers): planet, radius, orbit, max_radius targets at alpha >= COARSE_ALPHA_MIN.
                     # Measured against 64 steps (order 3, 20 random directions, f0 0.9-1.1, e0 <= 0.15, tau <=
                     # 0.38): alpha 1.4 at most 7.6e-9 relative in r and t (3 steps; 2 steps 1.5e-7, 6 steps
                     # 3.7e-11), alpha 2 3.5e-11; alpha 0 up to 4.5e-7 at tau 0.19 -- so alpha 0 keeps N_SEMI.
                     # The Mars flyby's NLP: Hessian 417k SX instructions against 611k, nlpsol 0.54 against 0.79 s,
                     # a solve 48 against 62 ms; the window's 19 optima the 6-step ones. 2 steps (352k, 0.45 s)
                     # sent the long 2030-08-10's first start astray: 12 solves instead of 4, 2.1 s instead of 0.5
COARSE_ALPHA_MIN = 1.0
COARSE_FRAC = 0.01   # a coarse-step optimum stands when its model_diff is within this fraction of the expected
                     # error (a tenth of MODEL_FRAC); else the case is solved again with N_SEMI steps
N_GAUSS = 12          # Gauss-Legendre nodes of the min_dv slow quadrature
ESC_MARGIN = 0.9      # fraction of the analytic escape phit allowed as the upper bound
PHIT_MAX_A2 = 3.0     # alpha = 2 (no finite escape): f/f0 >= exp(-6)
# the escape phit scales as 1/|eta| (eq. (80)): the transverse bound is divided by the smallest |eta|
# the angles allow, floored so that a (near-)radial direction (no escape at first order) keeps a
# finite bound: fixed angles up to 87 deg are exact (cos 87 deg = 0.052). Free angles keep the
# transverse bound (floor 1): it is inside the domain for every angle, and a wider box coarsened
# the grid guess and lost optimal rows of the Mars window scan (1 infeasible, 2 refine failures
# and a 16 % slower optimum out of 19 dates with the floor at 0.5)
ETA_FLOOR_FIXED = 0.05
ETA_FLOOR_FREE = 1.0
FEAS_TOL = 1e-7       # scaled constraint violation accepted as "reached"
MAX_SHAPES = 6        # Optimizers an OptimizerCache keeps (each 100-250 MB of CasADi graphs; LRU evicted)
GRID_MAX = 3000       # initial-guess grid points (all evaluated at once, numpy)
POINT_REVS_MAX = 4    # point targets: revolution counts tried (fewest first)
ARRIVE_VIOL = 0.01    # min_time radius / orbit-p targets: a grid point (its first arrivals included) this close to
ARRIVE_GAIN = 0.05    # the target whose time beats the optimum found by this fraction is one more start
                      # (optimize.arrivals.better_start: a later arrival found from the start rule's point)
VARY_HELP = ("angle_deg, elevation_deg, revs (or phi_end), e, omega_deg, f, epsilon, "
             "arcs[i].angle_deg, arcs[i].elevation_deg, arcs[i].revs, "
             "vinf_kms, vinf_angle_deg (launches: a departure section)")
# planet targets (flyby / rendezvous)
VINF_MAX_KMS = 3.0    # default upper bound of a free launch excess speed without departure.vinf_kms
OUTER_MAX = 3         # re-solves with the planet's conic re-osculated at the arrival epoch
EPOCH_STEPS = (0.25, 0.5, 0.75, 1.0)   # the outer iteration's fallback: the conic's epoch in steps (planet.epoch_continuation)
STALE_MISS = 1e-6     # an optimal planet row's analytic miss from the real planet above this (r0): not valid, and why
MISS_TOL = 1e-8       # analytic miss from the true planet position (r0) that ends the outer iteration
N_TRY = 3             # revolution counts N tried (best by the grid's objective first)
NEAR_VIOL = 0.05      # planet targets: starts from grid points within this of the least scaled violation;
LOOSE_VIOL = 0.3      # with multistart >= 2 also, per revolution count, the best-objective point within this
LOOSE_GAIN = 0.75     # when its grid objective beats the near points' best by 1 - LOOSE_GAIN of it (a faster
                      # family a little farther from the target on the grid: with the dense arc-length grid,
                      # Mars 2030-09-09's 345-day flyby lies at 0.30 while an 888-day one reaches 0.05)
N_FEAS = 4            # objective feasible: starts per N, the grid points closest to the target (a fixed
                      # time and epsilon leave a small feasible set: the closest point alone missed it)
BODY_EQ = {"flyby": 2, "rendezvous": 4}
SCREEN = True         # planet targets screen each start with the cheap `linear` NLP (first, second: solved from
                      # the screened point; every method: starts whose screens coincide solved once, SCREEN_SAME)
SCREEN_MARGIN = 0.15  # a screened start is solved only if its linear objective is within 15 % of the best
                      # (linear vs second time of flight differ by O(eps) .. O(e): measured 7 % for Mars)
SCREEN_SAME = 1e-8    # two starts (same N) whose screened optima agree to this (max norm, decision vector)
                      # are one start: the later is not solved. Measured on the Mars window's 19 dates: the
                      # coinciding screens agree to 8e-16 .. 5e-15, distinct ones differ by 0.44 .. 2.6
HOPELESS_VIOL = 0.3   # grid's best scaled miss above which a start the screen cannot solve is not tried
PROJ_MAX = 1e-4       # largest scaled target change projected (re-osculation) instead of re-solved
PROJ_TOL = 1e-12      # projection converged (scaled constraint residual)
PROJ_IT = 8
STALL_IT = 20         # exploratory planet-target starts: stopped after this many iterations ...
STALL_VIOL = 0.02     # ... while the scaled constraint violation is still above this
# honesty: expected numeric error of an optimum, relative to the distance scale (validity column)
# first approximation: error/eps in r grows with e. Measured max |u_num/u - 1|/eps at eps = 0.0025
# on the cases of tests/test_first.py::test_convergence_order_one (alpha 0, 0.7, 1.4, 2.6, 3;
# 0 and 45 deg; window f >= f0/2): 3.97 (e0 = 0), 5.99 (0.1), 11.27 (0.3), 22.29 (0.5, alpha 0,
# 45 deg). Bound: max(ERR_FIRST, ERR_FIRST_FIT(e)) with the fit 4 + 20 e + 50 e^2 above every
# measured point (6.5, 14.5, 26.5 at e = 0.1, 0.3, 0.5); see err_first
ERR_FIRST = 11.0      # floor: (2-11) eps relative in r at small e (docs/notes/thesis-check.md §4)
ERR_FIRST_FIT = (4.0, 20.0, 50.0)
ERR_LIN_E2 = 14.0     # linearized e: O(e0^2) floor, 1.3-14 % at e0 = 0.1 (docs/notes/thesis-check.md §4)
ERR_SECOND = 30.0     # second, e0 = O(eps): 1.7e-4 at eps = 0.0025 (alpha 1.4, 0 deg) = 27 eps^2 (section 5.2)
ERR_SECOND_E2 = 2.5   # second, linearized U0 at finite e: 2.3e-2 at e0 = 0.1 (section 5.2)
ERR_HYBRID_EPS_E = 8.0  # hybrid U0: O(eps e), 1.8e-3 at eps = 0.0025, e0 = 0.1 = 7.2 eps e (section 5.2)
# semi (second-order averaging, all e): r error O(eps^2), absolute time error O(eps) -> a position
# miss of about (ERR_SEMI_R eps^2 + ERR_SEMI_T eps) r. ERR_SEMI_R: max r error / eps^2 measured by
# tests/test_semi.py at alpha 1.4-2.6 (16-23; alpha 0.7 near the escape reaches 85, flagged by the
# local-ratio check); ERR_SEMI_T: the Mars-2030 window's largest analytic miss_numeric / (eps r) is
# 0.78 (eps = 0.03; scripts in the issue-10 note), rounded up to 1
ERR_SEMI_R = 25.0
ERR_SEMI_T = 1.0
# semi3 (third-order averaging): r error O(eps^3), absolute time O(eps^2). ERR_SEMI3_R: the largest
# r error / eps^3 of tests/test_semi.py's third-order cases (111 at alpha 0.7 near the escape; 41-80
# elsewhere), rounded up; ERR_SEMI3_T: the Mars-2030 window's largest analytic miss_numeric /
# (eps^2 r) = 0.46 (2030-08-10, eps = 0.03), doubled
ERR_SEMI3_R = 120.0
ERR_SEMI3_T = 1.0
# The time terms stay the Mars window's, not a worst case: scripts/semi_error_sweep.py measures the
# end's time error as a miss over r at circular speed, |dt| r^-1.5: at alpha 1.4 up to 3.3 eps (semi)
# and 9.4 eps^2 = 2.6 lam^2 (semi3), on eccentric starts with a radial component
# (e0 0.4, 45 deg, tau 0.3); such rows are flagged (their miss exceeds the budget), never passed. A
# per-alpha budget at twice those maxima (semi3 6-119 lam^2) was tried on 2026-12-24: the planar
# Mars window's budget became 80x its largest miss, and the 3-D window's 780-day family (misses
# 0.013-0.022 AU, flight times 0.3-0.8 % off the refined, from the 3-D approximation, not the
# averaging: the same dates planar miss 2e-4 AU) turned valid, a confident wrong number; reverted
# ... and the r term is at least c lam^p (shape.err_semi), lam the arc's largest local thrust/gravity
# ratio eps r^(2-alpha) (the column eps_local_max: the expansion's own small parameter), c twice the
# largest max-over-arc r error / lam^p measured by scripts/semi_error_sweep.py (1042 arcs against the
# numeric judge: the alphas of ERR_SEMI_ALPHA, e0 0 / 0.2 / 0.4, 0 and 45 deg, tau 0.1-0.3, eps
# 0.0025-0.02, lam <= 0.05), rounded up, the larger neighbour between grid alphas. Measured per lam^p:
# semi 12.8, 7.5, 4.6, 2.6, 13.9, 13.2, 12.1, 19.4, semi3 52.5, 19.5, 13.5, 6.7, 12.4, 21.8, 52.7, 198.9;
# per eps^p semi 960, 264, 94, 10, 14, 20, 24, 40 and semi3 140919, 1847, 482, 39, 12, 38, 96, 457: the
# eps terms alone were below the errors at alpha 0-1 (nuclear-electric optima invalid as soon as r
# grew: 69 of big-study's 126) and at alpha 3-4. The eps terms stay as the floor: their slack is what
# covers the along-track and 3-D parts the sweep does not measure (a 3-D Venus flyby's miss 3.5e-3 AU
# at eps 0.03, tests/test_threed.py, is 3.8 eps^2)
ERR_SEMI_ALPHA = (0.0, 0.7, 1.0, 1.4, 2.0, 2.6, 3.0, 4.0)
ERR_SEMI_R_LAM = (26.0, 15.0, 10.0, 6.0, 28.0, 27.0, 25.0, 39.0)
ERR_SEMI3_R_LAM = (105.0, 39.0, 27.0, 14.0, 25.0, 44.0, 106.0, 398.0)
MODEL_FRAC = 0.1      # the NLP's fixed-step analytic end may differ from the method's converged one by this
                      # fraction of the expected error (Report.validity). Measured: 1e-11..3.3e-7 of it on 46
                      # radius-benchmark optima, 3e-11..8e-10 on the Mars window's 19; 0.1 of it at alpha 0 with
                      # a fixed 80-deg thrust over tau = 1.1; N_SEMI steps against converged ones within the
                      # NLP's own arc bounds: up to 6 % in r (alpha 0, fixed 87 deg, tau 4.2; 3 % at alpha 1.4)
VALIDITY_POINTS = 64  # points of the analytic re-propagation that checks the domain of an optimum
STALL_DF = 1e-13      # the refine's SLSQP ends on the noise floor (shooting.NoiseFloor): its scaled objective
STALL_ITERS = 10      # changed by < STALL_DF for STALL_ITERS iterations with the match summing below
STALL_VIOL_SUM = 1e-10  # STALL_VIOL_SUM (heyoka at 1e-12: the match's floor is 3-5e-12 r0 over 780 days)
STALL_ITERS_EXACT = 3  # STALL_ITERS when SLSQP has the judge's sensitivities (refine_jac): its steps are then no
                      # noise, and the first-order conditions held to 1e-13 .. 8e-8 at the Mars window's stops
KKT_TOL = 1e-4        # ... and is then certified optimal only if the first-order conditions hold to this
                      # (shooting.kkt_residual: 1.4e-7 .. 4e-5 at the Mars window's 18 optima SLSQP
                      # certified itself, 2.3e-4 at the analytic start it improves on 2030-07-21)
KKT_STEP = 1e-6       # central-difference step of those conditions (scaled variables; 1e-7 .. 1e-5 agree
                      # to 15 % on 2030-07-21)
REFINE_TOL = 1e-8     # refined numeric miss [r0] accepted as exact
MATCH_FLOOR = 1e-11   # a refine's match at or below this (max |residual|, r0) after SLSQP is at the judge's floor:
                      # no least-squares polish. Measured on the Mars window's 19 refines: SLSQP ends at 8e-14 ..
                      # 4.8e-12, and trf from there (xtol 1e-15) took 8-27 evaluations (5-17 ms) and ended at
                      # 5e-16 .. 1.1e-10, worse on 9 of the 19 (2030-10-09: 4.9e-13 -> 1.1e-10)
GN_FROM = 1e-9       # the refine's match above this after least squares: Gauss-Newton steps from there
GN_IT = 8            # (shooting.gauss_newton_match: at most GN_IT, central differences of step
GN_STEP = 1e-7       # GN_STEP (|z| + 1e-2) in the scaled variables)
NEWTON_IT = 12       # the refine's Newton steps on the first-order conditions (shooting.newton_kkt) before
NEWTON_H = 1e-6      # SLSQP takes over; the Lagrangian's Hessian by forward differences of step NEWTON_H (|z| + 1)
NEWTON_STEP_TOL = 1e-10  # converged: the match at MATCH_FLOOR and a step below this (scaled variables) or
NEWTON_GTOL = 1e-10  # the Lagrangian's gradient below this (the scaled objective; the 3-D judge's floor ~1e-11)
REFINE_MAXITER = 200  # SLSQP iterations / least-squares evaluations of a planet refine. 40 before
                      # 2026-12-21; measured on a 9 x 10 porkchop of sep-mars-2030-porkchop
                      # (min_epsilon at fixed times, same machine): 31 of 90 refines stopped at 40
                      # SLSQP iterations and 7 cells failed (4 of them by the limit: misses 5e-8 ..
                      # 3e-3 r0); at 200: 3 failed (not by the limit), 9 stop at 200, the refined
                      # epsilon of the 83 cells refined both ways moves by at most 1e-7 (relative),
                      # refine time 14 -> 25 s for the 90 cells. Still stopped by the limit: the
                      # validity says the objective is not certified optimal (Refine._refine_done)
