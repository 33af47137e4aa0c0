# Square 0.3 yawed 45 deg on a 0.3 square base, centroid 2 mm inside the base's edge. Hand: base->top. All
# agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 14a-diamond-in
blocks:
- id: base
  size: [0.3, 0.3, 0.3]
  position: [0, 0, 0.15]
- id: top
  size: [0.3, 0.3, 0.2]
  position: [0.148, 0, 0.4]
  rpy: [0, 0, 0.7853981633974483]
