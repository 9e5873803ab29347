"""Signal processing shared by every command: smoothing (:mod:`.smooth`) and noise (:mod:`.noise`)."""
