# Ground at z = -0.5. Hand: lo->hi. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 17a-ground-neg
ground: {z: -0.5}
blocks:
- id: lo
  size: [0.4, 0.4, 0.3]
  position: [0, 0, -0.35]
- id: hi
  size: [0.3, 0.3, 0.2]
  position: [0.12, 0, -0.1]
