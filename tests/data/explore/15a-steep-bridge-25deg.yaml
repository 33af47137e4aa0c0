# Plank at 25 deg on two edges (L outer, R inner): needs friction tan 25 = 0.466 < 0.5. Hand: L->P, R->P. All
# agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 15a-steep-bridge-25deg
blocks:
- id: L
  size: [0.3, 0.4, 0.3]
  position: [-0.4, 0, 0.15]
- id: R
  size: [0.3, 0.4, 0.673046]
  position: [0.4, 0, 0.336523]
- id: P
  size: [1.2, 0.3, 0.08]
  position: [-0.159066, 0, 0.526431]
  rpy: [0, -0.4363323129985824, 0]
