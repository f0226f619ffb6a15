"""The record of every request and its Rerun recording (SPEC §9, §13).

One module, one responsibility:

- ``store``: the rows (one per answered request) and their states, on a database; ``sqlite``
  (the embedded default) and ``postgres`` (several replicas) implement it;
- ``recorder``: the serving process's side: commit a row before the answer, serve
  recordings (drawn on demand when not drawn yet), retention, health; ``committer`` groups
  the commits of a store whose commit waits (PostgreSQL);
- ``worker``: a render worker, claiming rows with a lease and drawing them (``python -m
  service.recording.worker``); ``pool``: the service's own workers, as child processes;
  ``children``: how a child process is started;
- ``render``: the drawing of a recording from a row's validated models (the only Rerun user,
  with ``live``, which streams finished recordings to a running viewer);
- ``xxh32``: the checksum a recording's stream ends with, compiled.
"""
