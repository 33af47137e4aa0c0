# FINDING: offset 0.042 (blocks 1-4 centroid 0.105 > 0.1: falls). relscene (all models): consistent, SUPP chain,
# plan solved, exit 0, no warning; MuJoCo left alone: 1, 2, 3, 4 move. Per-block equilibrium with free forces
# from above cannot see it; only --pile-check hints (help 0.3-1.5 % of weight).
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 11b-tower-unstable
blocks:
- id: '0'
  size: [0.2, 0.2, 0.2]
  position: [0.0, 0, 0.1]
- id: '1'
  size: [0.2, 0.2, 0.2]
  position: [0.042, 0, 0.3]
- id: '2'
  size: [0.2, 0.2, 0.2]
  position: [0.084, 0, 0.5]
- id: '3'
  size: [0.2, 0.2, 0.2]
  position: [0.126, 0, 0.7]
- id: '4'
  size: [0.2, 0.2, 0.2]
  position: [0.168, 0, 0.9]
