# Cut from a MuJoCo pile (relscene generate --kind pile; pile-015-15001 / pile-020-20000 of bench fig6 --quick):
# the target and its neighbours, all but the target and one supporter made static. The convex relaxation's
# solution without that supporter is not coherent (friction of one group in several directions), so Ipopt decides.
name: ipopt-13
mu_max: 0.658036828
tolerance: 0.004
compliance: 3.0e-06
ground: {z: 0.0}
open_side: +x
blocks:
  - {id: '4', size: [0.33334318, 0.120708347, 0.178963546], position: [1.211382927, 0.085460835, 0.089481301], quat_wxyz: [1.398e-06, -0.998593054, -0.053027468, 3.25e-07], static: true, mass: 7.761540665}
  - {id: '6', size: [0.360476427, 0.162635953, 0.315897092], position: [0.857237296, 0.176325859, 0.221580621], quat_wxyz: [0.88610421, -0.28448006, -0.267908023, 0.249230245], mass: 9.52100506}
  - {id: '7', size: [0.185626139, 0.180255582, 0.377554361], position: [0.952738174, -0.30706756, 0.188776663], quat_wxyz: [6.24e-07, -0.711228858, -0.702960534, 8.02e-07], static: true, mass: 3.398655807}
  - {id: '8', size: [0.236582233, 0.13241762, 0.197218032], position: [0.737322227, -0.148592287, 0.140770926], quat_wxyz: [0.286887937, -0.314248366, -0.664212867, -0.614625532], static: true, mass: 9.068087918}
  - {id: '12', size: [0.186849743, 0.391180934, 0.154329283], position: [0.587966927, -0.097916596, 0.358476932], quat_wxyz: [0.566587512, 0.02669508, -0.001568634, 0.823567547], static: true, mass: 6.183627354}
  - {id: '13', size: [0.257352837, 0.256359986, 0.191705997], position: [0.940307313, -0.05358271, 0.265053494], quat_wxyz: [0.915527426, -0.3385135, 0.205839881, 0.069628192], mass: 9.535238607}
  - {id: '16', size: [0.251350381, 0.367138911, 0.258090012], position: [1.267037173, -0.161748324, 0.215270678], quat_wxyz: [0.244199507, -0.525122194, 0.752845009, 0.312790145], static: true, mass: 9.235851724}
