# As 15a at 30 deg (needs 0.577 > 0.5). Hand: slides. All models: P inconsistent; MuJoCo: P moves. Agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 15b-steep-bridge-30deg
blocks:
- id: L
  size: [0.3, 0.4, 0.3]
  position: [-0.4, 0, 0.15]
- id: R
  size: [0.3, 0.4, 0.76188]
  position: [0.4, 0, 0.38094]
- id: P
  size: [1.2, 0.3, 0.08]
  position: [-0.180289, 0, 0.559641]
  rpy: [0, -0.5235987755982988, 0]
