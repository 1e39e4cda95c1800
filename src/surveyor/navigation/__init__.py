"""Navigation: costmaps, global planners, local control and speed limiting (Nav2's roles)."""
