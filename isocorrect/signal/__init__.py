"""Signal processing shared by every command: smoothing (:mod:`.smooth`), noise (:mod:`.noise`)
and the one differentiator (:mod:`.derivative`)."""
