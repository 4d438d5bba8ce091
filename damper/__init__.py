"""damper: stiffness K and damping C of springs and rubbers from actuator tests."""
