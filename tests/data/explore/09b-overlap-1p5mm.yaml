# Top box 1.5 mm into the lower one. Hand: lo->hi. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 09b-overlap-1p5mm
blocks:
- id: lo
  size: [0.4, 0.4, 0.3]
  position: [0, 0, 0.15]
- id: hi
  size: [0.3, 0.3, 0.2]
  position: [0, 0, 0.3985]
