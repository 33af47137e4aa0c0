# FINDING: slab leaning 50 deg on a static wall, mu 0.5. Hand (ladder with wall friction, 0.1-thick slab):
# stable up to tan(phi) = 1.5, 56.3 deg. MuJoCo: stays. cone/elastic: consistent; paper model: 'inconsistent
# slab' (no friction across a vertical plane, case c: its limit is tan(phi) = 1.1, 47.7 deg; 46 deg consistent,
# 49 deg inconsistent).
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 13a-lean-50deg
blocks:
- id: wall
  size: [0.2, 1.0, 1.5]
  position: [0.4, 0, 0.75]
  static: true
- id: slab
  size: [0.1, 0.4, 1.0]
  position: [-0.115162, 0, 0.359696]
  rpy: [0, 0.8726646259971648, 0]
