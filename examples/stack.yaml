# Fig. 7a of the paper: three boxes stacked on the ground.
name: stack
mu_max: 0.5
blocks:
  - {id: 0, size: [0.5, 0.4, 0.3], position: [0.0, 0.0, 0.15]}
  - {id: 1, size: [0.4, 0.4, 0.3], position: [0.02, 0.0, 0.45]}
  - {id: 2, size: [0.3, 0.3, 0.25], position: [-0.01, 0.02, 0.725]}
