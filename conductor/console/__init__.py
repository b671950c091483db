"""The operator console: a web page on 127.0.0.1 that shows a robot's live state and commands its walk.

``conductor console`` (:mod:`conductor.console.cli`) starts :mod:`conductor.console.server`,
which talks to the robot through :class:`~conductor.console.client.OperatorClient`
(the teleop link) and :class:`~conductor.streaming.StateSubscriber` (the state stream).
See ``docs/teleop-and-streaming.md``.
"""
