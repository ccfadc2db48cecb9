"""scripts/bench: runs the pipeline on clips, measures, evaluates, and rewrites its sections of
docs/BENCHMARKS.md.

A section is a module in s3o_bench/sections/ with NAME (its marker name), TITLE (one line), and
run(args) -> str (markdown); optional ORDER (int, default 50) places it in a new document.
`scripts/bench --only NAME ...` runs the chosen sections and replaces only the text between
`<!-- bench:NAME -->` and `<!-- /bench:NAME -->`, keeping everything else.

Modules: cli (the command), document (markers), clips (which clips, rendering them into the
cache), pipeline (running build/bin/s3o with wall time and peak memory per child), paper (the
paper's figures), table (markdown helpers).
"""
