"""Compare a model with measurements, find the missing effect, add it.

Modules: :mod:`.noise` (noise floor), :mod:`.compare` (fit and where it
fails), :mod:`.signatures` (describe a residual by docs/physics.md §3 signatures),
:mod:`.diagnose` (rank candidate effects), :mod:`.plugins` (user effects
from Python files), :mod:`.ladder` (model-ladder table), :mod:`.plots` and
:mod:`.report` (PNG and HTML).
"""
