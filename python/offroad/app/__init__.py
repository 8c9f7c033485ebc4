"""The application layer: the command line (:mod:`.cli`), the studies it runs (:mod:`.study`) and the demo
(:mod:`.demo`). Nothing in the library imports it."""
