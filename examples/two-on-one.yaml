# Fig. 7b of the paper: boxes 1 and 2 act on box 3, which acts on box 0.
name: two-on-one
mu_max: 0.5
blocks:
  - {id: 0, size: [0.6, 0.5, 0.3], position: [0.0, 0.0, 0.15]}
  - {id: 3, size: [0.6, 0.4, 0.3], position: [0.0, 0.0, 0.45]}
  - {id: 1, size: [0.28, 0.3, 0.25], position: [-0.15, 0.0, 0.725]}
  - {id: 2, size: [0.3, 0.3, 0.2], position: [0.14, 0.0, 0.70]}
