# 2 cm cubes on a 2 m cube. Hand: huge->t1, t1->t2. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 08-tiny-huge
blocks:
- id: huge
  size: [2, 2, 2]
  position: [0, 0, 1]
- id: t1
  size: [0.02, 0.02, 0.02]
  position: [0.5, 0.5, 2.01]
- id: t2
  size: [0.02, 0.02, 0.02]
  position: [0.505, 0.5, 2.03]
