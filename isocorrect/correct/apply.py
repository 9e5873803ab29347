"""The names of the correction as they were first published, kept importable.

The code lives in :mod:`.pipeline` (:func:`correct_session`, :func:`correct_file`),
:mod:`.settings` and :mod:`.result`, the writers in :mod:`isocorrect.io.write`; new code
imports from there.
"""

from __future__ import annotations

from isocorrect.correct.gravity import GRAVITY_MODELS
from isocorrect.correct.pipeline import (READABLE_EXTENSIONS, correct_file, correct_session,
                                         load_session)
from isocorrect.correct.plausibility import plausibility_warnings
from isocorrect.correct.result import SAMPLE_COLUMNS, CorrectionResult, public_input_name
from isocorrect.correct.settings import ApplySettings
from isocorrect.io.write import _arrow_table, output_names, write_columns, write_result

__all__ = ["ApplySettings", "CorrectionResult", "correct_session", "correct_file",
           "load_session", "write_result", "write_columns", "output_names", "SAMPLE_COLUMNS",
           "READABLE_EXTENSIONS", "plausibility_warnings", "public_input_name",
           "GRAVITY_MODELS", "_arrow_table"]
