# A plank over two blocks with a gap between them.
name: bridge
mu_max: 0.5
blocks:
  - {id: L, size: [0.3, 0.4, 0.4], position: [-0.35, 0.0, 0.2]}
  - {id: R, size: [0.3, 0.4, 0.4], position: [0.35, 0.0, 0.2]}
  - {id: P, size: [1.0, 0.4, 0.08], position: [0.0, 0.0, 0.44]}
