"""When a target counts as in equilibrium: the tolerances every SUPP path judges with, in one place.

Units: forces in the target's weights; torques divided by its half diagonal
(solvers.problem.TargetProblem.scale), so that one number serves both.

RESIDUAL_TOL = 1e-6
    A set of forces balances the target if each of the six equilibrium
    equations is met to within this, and every force lies in its model's set
    (friction cones at mu_max, rays). Both SUPP paths judge so: the convex
    programs (Clarabel, solvers.conic) and Ipopt on the paper's program
    (solvers.paper), whose answer is re-checked against the friction bounds
    (Ipopt relaxes bounds by about 1e-8). So a target that stays only by the
    tolerance (friction a few parts in a million short, as a crate on a ramp
    whose tan(slope) is a hair above mu_max) gets the same answer whichever path
    decides it.

MARGINAL_TOL = RESIDUAL_TOL / 100
    A target that stays only by the tolerance is *marginal*: ``"marginal":
    true`` in the decision, and the planner counts the doubt against removal
    (the neighbour is treated as a supporter). On the certificate path: the
    exact convex program is infeasible and the tolerant one feasible. On
    Ipopt's path: the best residual (friction bounds re-checked, Ipopt's bound
    relaxation off) lies above MARGINAL_TOL. Exact solutions have residuals near
    1e-12; 1e-8 is far above solver noise and far below what the tolerance
    grants. (A certified stay whose coherent projection leaves a residual
    between the two is not marginal: that residual is the projection's, and
    Ipopt, started there, finds residuals near 1e-12.)

FIRM_MARGIN = 10 * RESIDUAL_TOL
    Clarabel's infeasibility certificate (a Farkas ray) bounds from below the
    residual any forces could reach. Above this bound the answer "no
    equilibrium" is firm; at or below it the convex program is solved once more
    with the residual minimised (tolerant form) to find which side of
    RESIDUAL_TOL the best forces lie on.

CONSISTENCY_CUT = 1e-9
    The linear test (solvers.conic: can the six equations be met at all,
    ignoring the cones?) drops singular values below this share of the largest,
    for the interior-point solver's sake. A target found "inconsistent" so is
    proven to have no equilibrium with forces below RESIDUAL_TOL / (cut * the
    largest singular value) weights (about 10^2 to 10^3 weights); the
    decision's detail says the bound.
"""

RESIDUAL_TOL = 1e-6
MARGINAL_TOL = RESIDUAL_TOL / 100
FIRM_MARGIN = 10 * RESIDUAL_TOL
CONSISTENCY_CUT = 1e-9
