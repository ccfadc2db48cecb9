"""The marker-delimited sections of docs/BENCHMARKS.md."""
import os
import re

HEADER = """# Benchmarks

Written by `scripts/bench` (code in `scripts/lib/s3o_bench/`). Each section below sits between
a pair of HTML-comment markers that name it and is rewritten only by `scripts/bench --only NAME`;
text outside the markers is kept as it is.
"""


def begin(name):
    return f"<!-- bench:{name} -->"


def end(name):
    return f"<!-- /bench:{name} -->"


def update(path, blocks, order=()):
    """Replaces (or appends, in `order`) each named block of the document at path; creates it
    with a header when missing. blocks: name -> markdown without the markers."""
    text = open(path).read() if os.path.exists(path) else HEADER
    names = [n for n in order if n in blocks] + [n for n in blocks if n not in order]
    for name in names:
        body = f"{begin(name)}\n{blocks[name].strip()}\n{end(name)}"
        pat = re.compile(re.escape(begin(name)) + r".*?" + re.escape(end(name)), re.S)
        if pat.search(text):
            text = pat.sub(lambda m: body, text, count=1)
        else:
            text = text.rstrip("\n") + "\n\n" + body + "\n"
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text if text.endswith("\n") else text + "\n")
    os.replace(tmp, path)
    return text


def sections_in(path):
    """Names of the sections present in the document."""
    if not os.path.exists(path):
        return []
    return re.findall(r"<!-- bench:([\w.-]+) -->", open(path).read())
