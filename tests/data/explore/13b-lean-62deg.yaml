# Slab leaning 62 deg (beyond 56.3 deg). Hand: slides. All models: inconsistent; MuJoCo: slab moves. Agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 13b-lean-62deg
blocks:
- id: wall
  size: [0.2, 1.0, 1.5]
  position: [0.4, 0, 0.75]
  static: true
- id: slab
  size: [0.1, 0.4, 1.0]
  position: [-0.164947, 0, 0.278883]
  rpy: [0, 1.0821041362364843, 0]
