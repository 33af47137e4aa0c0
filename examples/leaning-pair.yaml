# Fig. 7c of the paper: two slabs leaning on each other; neither can go first.
# A leans 15 deg towards B, its top edge against B's face; B (1.3 m long) leans 25 deg back onto A.
# SUPP judges each slab with the other held, as the paper does. With both free, mu_max 0.5 is too little at the
# ground: left alone in MuJoCo the pair slides (relscene validate --plan: 'left alone ... moved: A, B'), and the pile
# check's compliant model balances it only with help of 2.9 % (A) and 2.0 % (B) of their weights; at mu_max 0.8
# it stands in MuJoCo (relscene validate examples/leaning-pair.yaml --plan --mu-max 0.8).
name: leaning-pair
mu_max: 0.5
blocks:
  - {id: A, size: [0.1, 0.4, 1.0], position: [0.081113, 0.0, 0.495904], rpy: [0.0, 0.2617993878, 0.0]}
  - {id: B, size: [0.1, 0.4, 1.3], position: [0.479851, 0.0, 0.610231], rpy: [0.0, -0.4363323130, 0.0]}
