"""The in-process closed loop (:mod:`.simulate`, ``tdc sim``) and its run written as the bag a
live run records (:mod:`.bag_output`)."""
