"""Reading ergometer exports and writing results.

- :mod:`isocorrect.io.session`: the :class:`Session` every reader returns (SI, model frame).
- :mod:`isocorrect.io.write`: atomic writing of tables with their provenance record.
"""
