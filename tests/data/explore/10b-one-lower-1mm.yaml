# B 2 mm lower (exactly the tolerance; no T-B contact), T's centroid over B: relscene lists T inconsistent
# (right for the contacts it has); MuJoCo: T settles 2 mm onto B, nothing moves by 1 cm.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 10b-one-lower-1mm
blocks:
- id: A
  size: [0.3, 0.4, 0.3]
  position: [-0.15, 0, 0.15]
- id: B
  size: [0.3, 0.4, 0.298]
  position: [0.15, 0, 0.149]
- id: T
  size: [0.4, 0.3, 0.2]
  position: [0.05, 0, 0.4]
