# The slab of 04 leaning on a heavy movable box. Hand: box->slab only. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 05-lean-on-box
blocks:
- id: box
  size: [0.4, 0.6, 1.2]
  position: [0.5, 0, 0.6]
  mass: 100.0
- id: slab
  size: [0.1, 0.4, 1.0]
  position: [0.082005, 0, 0.486947]
  rpy: [0, 0.3490658503988659, 0]
  mass: 5.0
