# FINDING (lever from a light block): plank T (10 kg) on A (under its left end, x -0.5..-0.3) and B (x -0.1..0.2, under
# its centroid); C (0.5 kg) lies on T's left end. Hand: without B, T tips about A's edge unless something presses its
# left end down with 1.5 x T's weight; C weighs 0.05 x T's: SUPP(B, T). relscene (paper, cone, elastic): B->T false
# ('geometry: vertical forces below and pushes from above balance the target (a lever)'): a push from above is not
# bounded by the pusher's weight. validate's physics (every other block held) agrees with relscene (F1 1.0): C held
# is a clamp. See 19b for a plan that drops T.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / validate --plan
name: 19-light-counterweight
blocks:
  - {id: A, size: [0.3, 0.3, 0.3], position: [-0.45, 0, 0.15]}
  - {id: B, size: [0.3, 0.3, 0.3], position: [0.05, 0, 0.15]}
  - {id: T, size: [1.0, 0.3, 0.1], position: [0.0, 0, 0.35], mass: 10.0}
  - {id: C, size: [0.15, 0.3, 0.1], position: [-0.42, 0, 0.45], mass: 0.5}
