# A crate X on a fixed ramp tilted 20 deg, chocked by a crate Z just downhill of it.
# Alone on the ramp a crate slides once tan(20 deg) = 0.364 exceeds the friction it is
# granted: at mu_max 0.5 X stays without Z, so Z supports nothing; with a friction
# margin above 1 - 0.364 / 0.5 = 0.27 (say --friction-margin 0.3: SUPP decided with 0.35)
# X needs Z, and Z, which nothing holds uphill, is not in equilibrium itself.
name: chocked-on-ramp
mu_max: 0.5
blocks:
  - {id: ramp, size: [2.0, 0.6, 0.2], position: [1.0, 0.0, 0.5], rpy: [0.0, -0.3490658504, 0.0], static: true}
  - {id: X, size: [0.2, 0.2, 0.2], position: [1.025565, 0.0, 0.722141], rpy: [0.0, -0.3490658504, 0.0]}
  - {id: Z, size: [0.2, 0.2, 0.2], position: [0.837627, 0.0, 0.653737], rpy: [0.0, -0.3490658504, 0.0]}
