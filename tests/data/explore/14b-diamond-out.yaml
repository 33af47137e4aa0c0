# As 14a, centroid 2 mm outside. Hand: falls. All models: top inconsistent; MuJoCo: top moves. Agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 14b-diamond-out
blocks:
- id: base
  size: [0.3, 0.3, 0.3]
  position: [0, 0, 0.15]
- id: top
  size: [0.3, 0.3, 0.2]
  position: [0.152, 0, 0.4]
  rpy: [0, 0, 0.7853981633974483]
