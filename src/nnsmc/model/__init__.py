"""The arm model: the robot description (robot), the built-in arms (robots) and arms loaded from URDF
and MJCF files (loading), rigid-body dynamics (dynamics, Eq. 1) and kinematics of any serial chain,
and the MJCF writer (mjcf). Imports nothing from the rest of the package but its foundations."""
