# 5 cubes 0.2, offset 0.038 per level (blocks 1-4 centroid 0.095 from block 0's centre, < 0.1). Hand: chain
# 0->1->2->3->4. All agree.
# made by hand (helper 'explore', 2026-12-16); run: relscene analyze / plan / validate --plan
name: 11a-tower-stable
blocks:
- id: '0'
  size: [0.2, 0.2, 0.2]
  position: [0.0, 0, 0.1]
- id: '1'
  size: [0.2, 0.2, 0.2]
  position: [0.038, 0, 0.3]
- id: '2'
  size: [0.2, 0.2, 0.2]
  position: [0.076, 0, 0.5]
- id: '3'
  size: [0.2, 0.2, 0.2]
  position: [0.114, 0, 0.7]
- id: '4'
  size: [0.2, 0.2, 0.2]
  position: [0.152, 0, 0.9]
