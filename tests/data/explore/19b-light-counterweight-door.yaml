# FINDING: 19 with a door at +x. relscene plan --goal B (also with --relations-check): 'B by door'. Replayed in MuJoCo
# (every block free, 1 s): T and C fall (C 40 cm, 22 deg). --profile perceived (pile check, real masses) refuses B.
# made by hand (helper 'explore', 2026-12-16); run: relscene plan tests/data/explore/19b-light-counterweight-door.yaml --goal B
name: 19-light-counterweight
open_side: +x
blocks:
  - {id: A, size: [0.3, 0.3, 0.3], position: [-0.45, 0, 0.15]}
  - {id: B, size: [0.3, 0.3, 0.3], position: [0.05, 0, 0.15]}
  - {id: T, size: [1.0, 0.3, 0.1], position: [0.0, 0, 0.35], mass: 10.0}
  - {id: C, size: [0.15, 0.3, 0.1], position: [-0.42, 0, 0.45], mass: 0.5}
