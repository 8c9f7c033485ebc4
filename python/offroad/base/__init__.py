"""The base layer: what every other layer of offroad may use, and which uses none of them.

Errors and warnings (:mod:`.errors`), the paper's constants (:mod:`.constants`),
argument checks (:mod:`.checks`), resource limits (:mod:`.limits`), the grid
frames (:mod:`.frame`), text for messages (:mod:`.text`) and files written
whole or not at all (:mod:`.files`). Nothing here imports another offroad
module but the compiled core.
"""
