# A plank on three legs: any one leg can go, but not two of them next to each
# other. Pairwise SUPP sees no supporter of the plank; the support sets
# (relscene --support-sets 2) are {L, M} and {M, R}.
name: plank-on-three
mu_max: 0.5
blocks:
  - {id: L, size: [0.3, 0.3, 0.4], position: [-0.8, 0.0, 0.2]}
  - {id: M, size: [0.3, 0.3, 0.4], position: [0.0, 0.0, 0.2]}
  - {id: R, size: [0.3, 0.3, 0.4], position: [0.8, 0.0, 0.2]}
  - {id: P, size: [2.0, 0.3, 0.1], position: [0.0, 0.0, 0.45]}
