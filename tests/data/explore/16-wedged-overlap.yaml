# Middle box overlapping its side neighbours by 1.5 mm each side, box on top. Hand: M->T. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 16-wedged-overlap
blocks:
- id: W
  size: [0.3, 0.4, 0.3]
  position: [-0.2985, 0, 0.15]
- id: M
  size: [0.3, 0.4, 0.3]
  position: [0, 0, 0.15]
- id: E
  size: [0.3, 0.4, 0.3]
  position: [0.2985, 0, 0.15]
- id: T
  size: [0.2, 0.2, 0.2]
  position: [0, 0, 0.4]
