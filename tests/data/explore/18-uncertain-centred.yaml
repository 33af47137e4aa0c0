# FINDING (P(SUPP)): B centred on A (0.3 on 0.4), poses +-3 mm / 0.5 deg, tolerance 10 mm (the README rule: 2 x 3 mm + 2 x 0.2 m x 0.5 deg = 9.5 mm).
# Hand: in every sample removing A drops B (B touches A only): P(SUPP(A, B)) = 1. relscene analyze: 0.97 (0.94 at the
# default 2 mm): in sample 31 the two faces differ by 1.9 deg, the contact is an edge, B has no equilibrium, and an
# inconsistent target counts as no support (app/sampling.py's docstring says so).
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze tests/data/explore/18-uncertain-centred.yaml
tolerance: 0.01
uncertainty: {position: 0.003, angle_deg: 0.5}
blocks: [{id: A, size: [0.4, 0.4, 0.4], position: [0, 0, 0.2]}, {id: B, size: [0.3, 0.3, 0.3], position: [0, 0, 0.55]}]
