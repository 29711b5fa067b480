#!/usr/bin/env python3
"""Functions longer than N lines (default 80) in Rust files, outside #[cfg(test)] items and
tests.rs files. Lines counted from the `fn` line to its closing brace, inclusive.
Usage: long_fns.py [N] DIR..."""
import re, sys, os

def strip(text):
    """Blank out comments, strings and char literals (keep newlines and braces of code)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith('//', i):
            j = text.find('\n', i); j = n if j < 0 else j
            out.append(' ' * (j - i)); i = j
        elif text.startswith('/*', i):
            depth, j = 1, i + 2
            while j < n and depth:
                if text.startswith('/*', j): depth += 1; j += 2
                elif text.startswith('*/', j): depth -= 1; j += 2
                else: j += 1
            out.append(re.sub(r'[^\n]', ' ', text[i:j])); i = j
        elif (m := re.match(r'(b?r)(#*)"', text[i:i+40])) and (i == 0 or not (text[i-1].isalnum() or text[i-1] == '_')):
            close = '"' + m.group(2)
            j = text.find(close, i + len(m.group(0))) + len(close)
            out.append(re.sub(r'[^\n]', ' ', text[i:j])); i = j
        elif c == '"':
            j = i + 1
            while text[j] != '"':
                j += 2 if text[j] == '\\' else 1
            j += 1
            out.append(re.sub(r'[^\n]', ' ', text[i:j])); i = j
        elif c == "'":
            m = re.match(r"'(\\.[^']*|[^\\'])'", text[i:i+12])
            if m:
                out.append(' ' * len(m.group(0))); i += len(m.group(0))
            else:
                out.append(c); i += 1  # a lifetime
        else:
            out.append(c); i += 1
    return ''.join(out)

def match_brace(code, k):
    depth = 0
    for j in range(k, len(code)):
        if code[j] == '{': depth += 1
        elif code[j] == '}':
            depth -= 1
            if depth == 0: return j
    return len(code) - 1

def test_spans(code):
    spans = []
    for m in re.finditer(r'#\[cfg\(test\)\]', code):
        k = code.find('{', m.end()); semi = code.find(';', m.end())
        if semi != -1 and semi < k: continue
        spans.append((m.start(), match_brace(code, k)))
    return spans

def long_fns(path, limit):
    text = open(path).read()
    code = strip(text)
    tests = test_spans(code)
    res = []
    for m in re.finditer(r'\bfn\s+([A-Za-z_][A-Za-z0-9_]*)', code):
        if any(a <= m.start() <= b for a, b in tests): continue
        # body: first '{' at depth 0 of parens/brackets after the signature, unless ';' first
        j, par = m.end(), 0
        while j < len(code):
            ch = code[j]
            if ch in '([<': par += ch != '<'
            if ch in ')]': par -= 1
            if ch == ';' and par == 0: j = -1; break
            if ch == '{' and par == 0: break
            j += 1
        if j < 0 or j >= len(code): continue
        end = match_brace(code, j)
        a = code.count('\n', 0, m.start()) + 1; b = code.count('\n', 0, end) + 1
        if b - a + 1 > limit: res.append((b - a + 1, path, a, b, m.group(1)))
    return res

limit = int(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1].isdigit() else 80
dirs = [d for d in sys.argv[1:] if not d.isdigit()] or ['src']
found = []
for d in dirs:
    for root, _, files in os.walk(d):
        for f in files:
            if f.endswith('.rs') and f != 'tests.rs':
                found += long_fns(os.path.join(root, f), limit)
for n, p, a, b, name in sorted(found, reverse=True):
    print(f"{n:4d} lines  {p}:{a}-{b}  fn {name}")
print(f"{len(found)} function(s) over {limit} lines")
