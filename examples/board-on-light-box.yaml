# A heavy board X (10 kg) leans at atan(0.5) = 26.6 deg on a light box Y (1 kg), its
# bottom edge on the ground; a heavy box Z (10 kg) stands against Y's far side.
# mu_max 0.5. X needs a push P from Y: moments about its bottom edge, with Y's
# friction mu * P helping, give P = W_X tan(a) / (2 (1 + mu tan(a))) = 2 kg-weight.
# Without Z, Y gives way: its ground friction holds at most mu (W_Y + mu P) = 1, and
# P at 0.89 m overturns it about its far edge (1.8 against 0.45 kg-weight m); X falls.
# One block at a time, its neighbours held, nothing needs Z: Y, with X held in place,
# rests on the ground (no SUPP(Z, Y), in every model and in physics). The pile check (all present
# blocks free at once) refuses Z until X is gone: order X, Z, Y, not Z, X, Y.
name: board-on-light-box
mu_max: 0.5
blocks:
  - {id: X, size: [0.05, 0.3, 1.0], position: [0.0, 0.0, 0.458394], rpy: [0.0, 0.463647609, 0.0], mass: 10}
  - {id: Y, size: [0.3, 0.3, 1.0], position: [0.395967, 0.0, 0.5], mass: 1}
  - {id: Z, size: [0.3, 0.3, 1.1], position: [0.695967, 0.0, 0.55], mass: 10}
