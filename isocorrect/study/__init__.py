"""The study: clinical outcomes across files (strength ratios with bounds), the study table,
and progress across visits.

- :mod:`.ratios`: conventional and functional H:Q, side-to-side deficit and limb
  symmetry index, raw and corrected, with first-order bounds (docs/summarize.md).
- :mod:`.peaks`: the peaks of one corrected file, and what the file says about
  side, joint and subject.
- :mod:`.table`: ``isocorrect summarize``: one tidy table per study.
- :mod:`.visits` and :mod:`.progress`: ``isocorrect progress``: a patient's visits, and the
  change of each measure between them against the smallest real difference.
"""

from __future__ import annotations
