# @package _global_
# Running library, 0.1 -> 3.5 m/s in 0.1 steps (35 entries), each warm-started from the last.
defaults:
  - /schema/library@library
  - _self_
  - override /maneuver: run

task: library
library:
  name: run_speeds
  parameter: speed
  start: 0.1
  stop: 3.5
  step: 0.1
  # Stepping-frequency schedule: single-stance duration bounds against speed, linear between
  # rows, applied per entry as bounds of the same NLP. The objective (∫|F|²+|M|² dt, the
  # default, conf/objective/force_squared_integral.yaml) puts each stance on its `min`, so
  # `min` sets the cadence: cycle 2·min from 1.00 s at 0.1 m/s to 0.54 s at 3.5 m/s, the span
  # of the paper's running references ("0.54-1.0 sec", §V-A).
  # Shape: human step frequency vs speed, mapped affinely onto the paper's 2.0-3.7 steps/s:
  #  * walking, SF ∝ v^0.58 (Grieve & Gear 1966, Ergonomics 9(5):379, doi:10.1080/00140136608964399),
  #    reaching the walk-run transition cadence of 135-140 steps/min near 2 m/s
  #    (Hum Mov Sci 90:103117, 2023, pubmed 37336086): human 0.41, 1.03, 1.54, 1.95, 2.30 steps/s
  #    at 0.1, 0.5, 1.0, 1.5, 2.0 m/s;
  #  * running, cadence nearly flat, speed gained by step length below ~65-70 % of top speed
  #    (PMC8523042): self-selected 77, 79, 80 strides/min at 2.4, 2.6, 2.9 m/s (van Oeveren et al.
  #    2017, PLoS ONE 12:e0184273), i.e. 2.60, 2.67, 2.75 steps/s taken at 2.5, 3.0, 3.5 m/s.
  #  Cassie cadence = 2.0 + 1.7 (f_human - 0.41) / (2.75 - 0.41) steps/s; min = 1 / cadence.
  # `max` = min + 0.05 s keeps the bounds loose (§IV-D) without letting the cadence drift.
  durations:   # of the schema's modes, stance_left and stance_right (srbm/config.py, DurationScheduleConfig)
    points:     # [speed m/s, min s, max s]
      - [0.1, 0.500, 0.550]
      - [0.5, 0.408, 0.458]
      - [1.0, 0.354, 0.404]
      - [1.5, 0.321, 0.371]
      - [2.0, 0.296, 0.346]
      - [2.5, 0.278, 0.328]
      - [3.0, 0.275, 0.325]
      - [3.5, 0.270, 0.320]
