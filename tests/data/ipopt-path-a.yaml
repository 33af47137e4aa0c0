# Cut from a MuJoCo pile (relscene generate --kind pile; pile-015-15001 / pile-020-20000 of bench fig6 --quick):
# the target and its neighbours, all but the target and one supporter made static. The convex relaxation's
# solution without that supporter is not coherent (friction of one group in several directions), so Ipopt decides.
name: ipopt-9
mu_max: 0.79158081
tolerance: 0.004
compliance: 3.0e-06
ground: {z: 0.0}
open_side: +x
blocks:
  - {id: wall-right, size: [0.96, 0.05, 1.04], position: [0.48, -0.425, 0.52], static: true}
  - {id: '2', size: [0.355417755, 0.148667366, 0.188725574], position: [0.776295261, -0.303140384, 0.177709107], quat_wxyz: [0.037875757, 0.706094306, -0.037889189, 0.706088286], static: true, mass: 8.097710463}
  - {id: '3', size: [0.139583507, 0.267942493, 0.361435305], position: [0.233147042, -0.268442229, 0.180716493], quat_wxyz: [0.717383129, 1.022e-06, -4.945e-06, -0.696678869], static: true, mass: 4.718018208}
  - {id: '8', size: [0.247713054, 0.241626119, 0.221756142], position: [0.601355622, -0.102666637, 0.355459417], quat_wxyz: [0.334238962, 0.047565359, 0.58997578, -0.733451043], mass: 9.202526182}
  - {id: '9', size: [0.384505845, 0.232428909, 0.142946953], position: [0.546967893, -0.32540699, 0.440427202], quat_wxyz: [0.091050891, 0.093548875, 0.691500023, -0.710482978], mass: 4.570056953}
