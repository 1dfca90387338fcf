"""What every velkin node is made of, one subject per module.

- ``base``: ``VelkinNode``, the one base class of the nodes, composed of the parts below.
- ``parameters``: typed parameters with descriptions and ranges (``declare``, ``self.p``, ``ParameterError``).
- ``model_source``: the robot model from ``robot_description`` / ``robot`` / the ``/robot_description`` topic,
  and what happens when a new model arrives.
- ``input_accounting``: malformed input dropped, counted and reported on ``/diagnostics``; ``read_joint_state``.
- ``kernel_warmup``: the node's compiled kernels loaded before its first subscription.
- ``executable``: ``run_node`` (init, spin, signals, shutdown, exit status) and ``make_executor``.
- ``qos``: the QoS profiles of velkin's topics.
- ``newest_command``: command subscriptions where the newest waiting command wins (a backlog is skipped, not worked off).
- ``control_timer``: a control loop's timer that stays quiet while commands step the loop.
"""
