# The DEFAULT objective: the paper's ∫(|F|² + |M|²) dt over the stance phases (§IV-B), kept as the
# default because it is the paper's. It grows with every mode's duration, so each phase sits
# on its lower duration bound: the timing is then chosen by the duration bounds, i.e. by a
# library's stepping-frequency schedule (library.durations in conf/library/run_speeds.yaml),
# as the paper does ("these durations control the stepping frequencies", §IV-D).
# Its term is the schema's default (srbm/config.py, ObjectiveConfig.term).
defaults:
  - /schema/objective@_here_
  - _self_
