"""Sections of docs/BENCHMARKS.md: one module each, with NAME, TITLE and run(args) -> str."""
