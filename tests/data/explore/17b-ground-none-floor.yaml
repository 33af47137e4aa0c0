# ground: none, a static floor slab. Hand: lo->hi. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 17b-ground-none-floor
ground: none
blocks:
- id: floor
  size: [2, 2, 0.1]
  position: [0, 0, -0.05]
  static: true
- id: lo
  size: [0.4, 0.4, 0.3]
  position: [0, 0, 0.15]
- id: hi
  size: [0.3, 0.3, 0.2]
  position: [0.12, 0, 0.4]
