# No intrinsic reward (method=random).
_target_: null
name: none
