"""The rig preflight (issue 31)."""
