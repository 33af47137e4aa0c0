# Ground at z = 1.0, two stacked boxes. Hand: lo->hi. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 06-ground-z1
ground: {z: 1.0}
blocks:
- id: lo
  size: [0.4, 0.4, 0.3]
  position: [0, 0, 1.15]
- id: hi
  size: [0.3, 0.3, 0.2]
  position: [0.02, 0, 1.4]
