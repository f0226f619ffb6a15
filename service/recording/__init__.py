"""The record of every request and its Rerun recording (SPEC §9, §13).

``render`` draws a recording from a request and its response; it is the only code of the service
that imports Rerun, with ``live`` (streaming finished recordings to a running viewer).
"""
