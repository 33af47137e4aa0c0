# Box yawed 30 deg on a larger box. Hand: SUPP base->top. relscene (paper/cone/elastic) and MuJoCo agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 01-rot30-on-box
blocks:
- id: base
  size: [0.6, 0.6, 0.3]
  position: [0, 0, 0.15]
- id: top
  size: [0.3, 0.3, 0.2]
  position: [0.05, 0, 0.4]
  rpy: [0, 0, 0.5235987755982988]
