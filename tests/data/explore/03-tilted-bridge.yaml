# Plank tilted 8.13 deg: its corner on L's top face (z 0.3), its face on R's inner top edge (z 0.4). Hand: L->P,
# R->P. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 03-tilted-bridge
blocks:
- id: L
  size: [0.3, 0.4, 0.3]
  position: [-0.4, 0, 0.15]
- id: R
  size: [0.3, 0.4, 0.4]
  position: [0.4, 0, 0.2]
- id: P
  size: [1.0, 0.3, 0.08]
  position: [0.039318, 0, 0.410309]
  rpy: [0, -0.14189705460416394, 0]
