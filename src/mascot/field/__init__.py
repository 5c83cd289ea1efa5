"""Field mode: robots without a world (docs/runtime.md, "Field mode").

One process per robot steps its unchanged agent on its own clock, reads its pose from a
robot port and commands it, senses its neighbours from their pose broadcasts and talks
to them peer to peer over Zenoh; every robot keeps its own journal, and the journals
merge into the run's record and files.

Modules: :mod:`~mascot.field.ports` (the robot port interface and the ``sim`` port),
:mod:`~mascot.field.schedule` (the drift-free control schedule),
:mod:`~mascot.field.loop` (one period, without clocks or sockets),
:mod:`~mascot.field.wire` (the field payloads and keys), :mod:`~mascot.field.journal`
(a robot's journal), :mod:`~mascot.field.merge` (journals to a
:class:`~mascot.run.record.RunRecord`), :mod:`~mascot.field.node` (the robot process),
:mod:`~mascot.field.recorder` (the passive recorder: ``mascot record``),
:mod:`~mascot.field.team` (a whole team on this machine: ``mascot field``).
"""
