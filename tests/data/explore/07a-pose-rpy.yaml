# Same pose as 07b (quat_xyzw) and 07c (quat_wxyz): roll 90 deg, yaw 0.6 rad. analyze --json identical for all
# three (paper, cone, elastic).
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 07a-pose-rpy
blocks:
- id: base
  size: [0.6, 0.6, 0.2]
  position: [0, 0, 0.1]
- id: T
  size: [0.2, 0.3, 0.4]
  position: [0.03, 0.01, 0.35]
  rpy: [1.5707963267948966, 0, 0.6]
