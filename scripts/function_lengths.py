#!/usr/bin/env python3
"""Lists the library functions of terraseg by length (lines from the line of
the function's name to its closing brace), longest first, with a brace-matching
scan of the .cpp/.hpp files (comments, strings and character literals are
blanked first). A lambda or a local class counts as part of its function.

Usage: scripts/function_lengths.py [--max N] [--top K] [ROOT]
  --max N         exit 1 and list the functions longer than N lines (the CTest check)
  --top K         print the K longest (default 15)
Library code: data/ model/ train/ infer/ fusion/ without the binaries' mains
(*_main.cpp) and without tests/ and experiments/.
"""
import argparse
import os
import re
import sys

LIB_DIRS = ["data", "model", "train", "infer", "fusion"]
NOT_FUNCTION = re.compile(r"\b(namespace|class|struct|union|enum)\b|=\s*$|^\s*extern\b")


def blank(text):
    """Comments, string and char literals replaced by spaces (newlines kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i)); i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j])); i = j
        elif c == 'R' and text.startswith('R"', i):
            m = re.match(r'R"([^(]*)\(', text[i:])
            end = text.find(")" + m.group(1) + '"', i) if m else -1
            j = n if end < 0 else end + len(m.group(1)) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j])); i = j
        elif c in "\"'":
            if c == "'" and i > 0 and text[i - 1].isalnum():  # digit separator 1'000
                out.append(" "); i += 1; continue
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + re.sub(r"[^\n]", " ", text[i + 1:j]) + c); i = j + 1
        elif c == "#" and (i == 0 or text[i - 1] == "\n"):  # preprocessor line
            j = i
            while True:
                k = text.find("\n", j)
                if k < 0: k = n; break
                if text[k - 1] != "\\": break
                j = k + 1
            out.append(" " * (k - i)); i = k
        else:
            out.append(c); i += 1
    return "".join(out)


def functions(path):
    text = blank(open(path, encoding="utf-8", errors="replace").read())
    res = []
    stack = []  # per open brace: 'fn' or 'scope' or 'block'
    header_start = 0
    line_of = [0] * (len(text) + 1)
    ln = 1
    for k, ch in enumerate(text):
        line_of[k] = ln
        if ch == "\n": ln += 1
    fn_open = None
    for k, ch in enumerate(text):
        if ch in ";{}":
            if ch == "{":
                in_fn = "fn" in stack
                header = text[header_start:k]
                kind = "block"
                if not in_fn:
                    h = " ".join(header.split())
                    if NOT_FUNCTION.search(h) or "(" not in h:
                        kind = "scope"
                    else:
                        kind = "fn"
                        m = re.search(r"([~\w:]+(?:operator\s*\S+?)?)\s*\(", h)
                        name = m.group(1) if m else h[:40]
                        first = header_start + len(header) - len(header.lstrip())
                        fn_open = (name, line_of[first])
                stack.append(kind)
            elif ch == "}":
                kind = stack.pop() if stack else "scope"
                if kind == "fn" and "fn" not in stack and fn_open:
                    res.append((line_of[k] - fn_open[1] + 1, path, fn_open[1], fn_open[0]))
                    fn_open = None
            elif ch == ";" and "fn" in stack:
                pass
            header_start = k + 1
        elif ch == ":" and "fn" not in stack and text[k - 1] != ":" and text[k + 1:k + 2] != ":":
            # access specifiers (public:) end a header; constructor initializer
            # lists do not (their header contains ')' before the ':').
            if ")" not in text[header_start:k]:
                header_start = k + 1
    return res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max", type=int, default=0)
    ap.add_argument("--top", type=int, default=15)
    ap.add_argument("root", nargs="?", default=os.path.join(os.path.dirname(__file__), ".."))
    a = ap.parse_args()
    allf = []
    for d in LIB_DIRS:
        for dp, _, files in os.walk(os.path.join(a.root, d)):
            for f in sorted(files):
                if f.endswith((".cpp", ".hpp")) and not f.endswith("_main.cpp"):
                    allf += functions(os.path.join(dp, f))
    allf.sort(key=lambda t: (-t[0], t[1], t[2]))
    rel = lambda p: os.path.relpath(p, a.root)
    if a.max:
        over = [t for t in allf if t[0] > a.max]
        for n, p, l, name in over:
            print(f"{n:5d}  {rel(p)}:{l}  {name}  (OVER: over {a.max} lines)")
        print(f"{len(allf)} library functions, {len(over)} longer than {a.max} lines; "
              f"longest {allf[0][0] if allf else 0}")
        return 1 if over else 0
    for n, p, l, name in allf[:a.top]:
        print(f"{n:5d}  {rel(p)}:{l}  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
