"""Signal processing shared by every command: smoothing (:mod:`.smooth`), robust statistics
(:mod:`.stats`), noise (:mod:`.noise`), differences between repetitions (:mod:`.pairing`) and
the one differentiator (:mod:`.derivative`)."""
