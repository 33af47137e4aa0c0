# A slab leaning at 30 deg on the top edge of a block, its bottom edge on the ground.
name: leaning-slab
mu_max: 0.5
blocks:
  - {id: C, size: [0.4, 0.4, 0.4], position: [1.0, 0.0, 0.2]}
  - {id: S, size: [1.0, 0.4, 0.05], position: [0.527692, 0.0, 0.271651], rpy: [0.0, -0.5235987756, 0.0]}
