# Slab 0.1x0.4x1.0 leaning 20 deg (pitch) on a static wall. Hand: stable, no movable supporter. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 04-lean-on-wall
blocks:
- id: wall
  size: [0.2, 1.0, 1.5]
  position: [0.4, 0, 0.75]
  static: true
- id: slab
  size: [0.1, 0.4, 1.0]
  position: [0.082005, 0, 0.486947]
  rpy: [0, 0.3490658503988659, 0]
