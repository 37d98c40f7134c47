"""What a run gives back and leaves on disk: results folders, result files and their manifest,
report.html and the RunResult. docs/architecture.md lists the modules.
"""
