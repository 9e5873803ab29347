"""Session reports a clinician reads: one self-contained HTML page per session.

- :mod:`.session`: correct the inputs, compare the files of one subject, write the pages;
- :mod:`.html`: the page (styles inline, print-friendly);
- :mod:`.figures`: the torque–angle figures (matplotlib, embedded as PNG data URLs).

See docs/report.md.
"""

from __future__ import annotations
