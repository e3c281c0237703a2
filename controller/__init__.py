"""omnisurf's control law: whole-body force-controlled surface tracking (pure numpy + pinocchio)."""
