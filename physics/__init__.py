"""Physics with MuJoCo: scene generation by simulation and physics checks of relations and plans."""
