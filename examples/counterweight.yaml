# Fig. 3 of the paper: plank B overhangs block D (its centroid beyond D's edge at
# x = 0.2) and is held down by the counterweight A on its other end. A is heavy enough
# (at one density for all blocks) for A and B together to stay on D when all are free.
name: counterweight
mu_max: 0.5
blocks:
  - {id: D, size: [0.4, 0.4, 0.4], position: [0.0, 0.0, 0.2]}
  - {id: B, size: [1.0, 0.4, 0.1], position: [0.35, 0.0, 0.45]}
  - {id: A, size: [0.3, 0.4, 0.4], position: [0.0, 0.0, 0.7]}
