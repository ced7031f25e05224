# SB3's SAC as it is: raw env states, no actor penalty, no gradient clipping (hx before issue 22).
normalize_states: false
policy_penalty: 0.0
penalty_form: max        # read only when policy_penalty > 0
grad_clip: null
batched_critics: true    # how the critics are computed, not a term: false gives SB3's separate critic MLPs
