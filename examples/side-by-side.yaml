# Two boxes side by side on the ground, touching along a vertical face.
name: side-by-side
mu_max: 0.5
blocks:
  - {id: A, size: [0.4, 0.4, 0.4], position: [0.0, 0.0, 0.2]}
  - {id: B, size: [0.4, 0.4, 0.3], position: [0.4, 0.05, 0.15]}
