"""The command line: a thin layer over the library.

Each command lives in its own module here and imports only typer and the
standard library at import time, so ``isocorrect --help`` starts fast; the
numerical libraries load inside the command when it runs.
"""
