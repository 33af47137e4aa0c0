"""Both SUPP paths on the reviewer's case (issue 19): the chocked crate X without its chock Z, mu_max = tan 20 deg (1 - delta).

    python benchmarks/friction_limit.py

Prints, per delta: the exact relaxation's status (Clarabel), the tolerant form's best residual, Ipopt's
cold-started answer and residual on the paper's program, and relscene's decision. docs/review.md has the table.
"""

from __future__ import annotations

import math

from relscene.relations.act import act_relations
from relscene.relations.cpsn import contact_network
from relscene.relations.loader import load_scene
from relscene.solvers.conic import ConicProgram
from relscene.solvers.paper import PaperProgram
from relscene.solvers.problem import target_problems
from relscene.solvers.supp import decide_target


def main() -> int:
    sc = load_scene("examples/chocked-on-ramp.yaml")
    contacts = contact_network(sc)
    X = {p.target: p for p in target_problems(sc, contacts, act_relations(contacts, sc.tolerances))}["X"]
    gone = frozenset(["Z"])
    print("| delta | exact relaxation | tolerant residual | Ipopt cold, residual | decision |")
    print("|---|---|---|---|---|")
    for delta in (1e-8, 1e-7, 1e-6, 3e-6, 5e-6):
        mu = math.tan(math.radians(20)) * (1 - delta)
        relaxation = ConicProgram(X, "relaxation", mu)
        exact = relaxation.solve(gone)
        tolerant = relaxation.solve_tolerant(gone) if exact.status == "infeasible" else None
        ipopt = PaperProgram(X, mu).solve(gone)
        d = {d.supporter: d for d in decide_target(X, "paper", mu).decisions}["Z"]
        best = "-" if tolerant is None else f"{tolerant.residual if tolerant.status == 'feasible' else tolerant.margin:.1e}"
        answer = {True: "stays", False: "falls", None: "unknown"}[ipopt.feasible] + (", marginal" if ipopt.marginal else "")
        decision = ("falls (SUPP)" if d.supp else "stays") + (", marginal" if d.marginal else "") + f" [{d.decided_by}]"
        print(f"| {delta:.0e} | {exact.status} | {best} | {ipopt.residual:.1e} ({answer}) | {decision} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
