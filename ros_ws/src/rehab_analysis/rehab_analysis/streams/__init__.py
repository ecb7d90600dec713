"""Per-stream accumulators of a session analysis, each with a typed result; composed by
:class:`rehab_analysis.session_analyzer.SessionAnalyzer`."""
