# T on A; B 5 cm lower, not touched. Hand: A->T. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 10a-one-lower-5cm
blocks:
- id: A
  size: [0.3, 0.4, 0.3]
  position: [-0.15, 0, 0.15]
- id: B
  size: [0.3, 0.4, 0.25]
  position: [0.15, 0, 0.125]
- id: T
  size: [0.4, 0.3, 0.2]
  position: [-0.1, 0, 0.4]
