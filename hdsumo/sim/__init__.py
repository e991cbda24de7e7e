"""SUMO: the one owner of libsumo and the SUMO tools (``simulation``), the vTypes and options every run
shares (``sumo_setup``), the log replay (``replay``), ``hdsumo replay``'s run of it (``replay_run``) and
the pictures (``render``).

May import: :mod:`hdsumo.common`, :mod:`hdsumo.datatypes`.
"""
