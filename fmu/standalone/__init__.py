"""Standalone FMUs: the components as C FMUs that need nothing but a C runtime (issue 26)."""
