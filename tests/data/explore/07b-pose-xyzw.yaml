# See 07a.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 07b-pose-xyzw
blocks:
- id: base
  size: [0.6, 0.6, 0.2]
  position: [0, 0, 0.1]
- id: T
  size: [0.2, 0.3, 0.4]
  position: [0.03, 0.01, 0.35]
  quat_xyzw: [0.6755249097756644, 0.20896434210788312, 0.20896434210788314, 0.6755249097756645]
