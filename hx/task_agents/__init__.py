"""Task agents: how the transfer's SB3 SAC learns the env's external reward [supp A.3, A.4].

Config group ``task_agent`` (conf/task_agent/*.yaml), one class each, built by experiment=transfer:
``sac`` (plain SAC, the default), ``psne`` (SAC acting with parameter-space noise on its actor),
``rnd_bonus`` (SAC on the task reward plus RND's novelty bonus). Each declares its parameters and
what it needs (:class:`hx.task_agents.base.TaskAgent`); transfer.py asks the object, never its name.
"""
