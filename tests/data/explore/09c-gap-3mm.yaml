# Top box 3 mm above (beyond the tolerance): refused, exit 2, 'touches nothing' (as documented).
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 09c-gap-3mm
blocks:
- id: lo
  size: [0.4, 0.4, 0.3]
  position: [0, 0, 0.15]
- id: hi
  size: [0.3, 0.3, 0.2]
  position: [0, 0, 0.403]
