# Harmonic overhang of 4 cubes at 98 % of each limit. Hand: 0->1->2->3. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 12-harmonic-98pct
blocks:
- id: '0'
  size: [0.2, 0.2, 0.2]
  position: [0.0, 0, 0.1]
- id: '1'
  size: [0.2, 0.2, 0.2]
  position: [0.032667, 0, 0.3]
- id: '2'
  size: [0.2, 0.2, 0.2]
  position: [0.081667, 0, 0.5]
- id: '3'
  size: [0.2, 0.2, 0.2]
  position: [0.179667, 0, 0.7]
