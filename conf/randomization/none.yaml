# @package randomization
# No dynamics randomization: the nominal model every episode.
defaults:
  - /schema/randomization/randomization@_here_
  - _self_

name: none
terms: {}
