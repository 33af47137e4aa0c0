# Box yawed 45 deg on two side-by-side boxes, centroid over B (x=0.05). Hand: SUPP B->T only. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 02-rot45-on-two
blocks:
- id: A
  size: [0.3, 0.4, 0.3]
  position: [-0.15, 0, 0.15]
- id: B
  size: [0.3, 0.4, 0.3]
  position: [0.15, 0, 0.15]
- id: T
  size: [0.25, 0.25, 0.2]
  position: [0.05, 0, 0.4]
  rpy: [0, 0, 0.7853981633974483]
