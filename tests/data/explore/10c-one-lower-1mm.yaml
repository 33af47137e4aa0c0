# B 1 mm lower (within tolerance), T's centroid over B. Hand: B->T. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 10c-one-lower-1mm
blocks:
- id: A
  size: [0.3, 0.4, 0.3]
  position: [-0.15, 0, 0.15]
- id: B
  size: [0.3, 0.4, 0.299]
  position: [0.15, 0, 0.1495]
- id: T
  size: [0.4, 0.3, 0.2]
  position: [0.05, 0, 0.4]
