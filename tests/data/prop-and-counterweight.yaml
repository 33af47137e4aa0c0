# A plank C on a block D overhangs D's edge (x = 0.2; its centroid at x = 0.35) and is held down at its back end by
# two blocks of the same height: A, a bridge from C to the pillar W (A's centroid over W), and K on C alone. Either
# holds C down; neither is needed while the other is present. The door is at +y, and every door corridor is free.
# tests/test_relations_check.py derives the plans.
name: prop-and-counterweight
mu_max: 0.5
open_side: +y
blocks:
  - {id: D, size: [0.4, 0.4, 0.4], position: [0.0, 0.0, 0.2]}
  - {id: W, size: [0.4, 0.4, 0.5], position: [-0.42, 0.0, 0.25]}
  - {id: C, size: [1.0, 0.4, 0.1], position: [0.35, 0.0, 0.45]}
  - {id: A, size: [0.4, 0.4, 0.1], position: [-0.25, 0.0, 0.55]}
  - {id: K, size: [0.2, 0.4, 0.1], position: [0.1, 0.0, 0.55]}
