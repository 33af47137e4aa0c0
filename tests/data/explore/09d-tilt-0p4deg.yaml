# Top box pitched 0.4 deg, one edge on the lower box. Hand: lo->hi. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 09d-tilt-0p4deg
blocks:
- id: lo
  size: [0.4, 0.4, 0.3]
  position: [0, 0, 0.15]
- id: hi
  size: [0.3, 0.3, 0.2]
  position: [0, 0, 0.401047]
  rpy: [0, 0.006981317007977318, 0]
