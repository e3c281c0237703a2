"""omnisurf's MuJoCo world: the robot from its description, the floor and the surfaces to press."""
