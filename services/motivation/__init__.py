"""motivation: needs, drives, the drive-goal graph and goal selection (issue 6)."""
