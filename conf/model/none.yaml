# No dynamics model (method=random).
_target_: null
name: none
