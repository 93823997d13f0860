# @package env
# Cassie's running environment: conf/env/locomotion.yaml (the composed robot's env), named for
# Cassie. `env=locomotion` (the default) is the same env for whichever robot= is composed.
defaults:
  - locomotion
  - _self_

name: cassie
