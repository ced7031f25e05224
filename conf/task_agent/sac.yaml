# Plain SB3 SAC on the env's task reward: the transfer's task agent [supp A.4] (the default).
# hx.task_agents.base.PlainSAC. Its hyper-parameters are transfer.agent (sac@transfer.agent=...).
_target_: hx.task_agents.base.PlainSAC
name: sac
