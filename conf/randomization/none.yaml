# @package randomization
# No dynamics randomization: the nominal model every episode (terms: the schema's default, {}).
defaults:
  - /schema/randomization/randomization@_here_
  - _self_

name: none
