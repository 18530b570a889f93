#!/usr/bin/python3
"""Functions longer than a limit (CI, seconds): every function body of the C++ files under the
given folders, from its signature's first line to its closing brace, lambdas counted with the
function that holds them. Prints each one over the limit and exits 1 when there is one.
    .ci/function-length.py [--max N] [--list] FOLDER...   (N default 80; --list: every function)

It reads the text, not the grammar: comments and string literals are blanked, then a '{' that
follows a ')' (and qualifiers such as const, noexcept, an initializer list or a trailing return
type) at namespace or class scope opens a function. That is enough for this tree's style
(.clang-format); a construct it misreads shows up as an odd name in --list.
"""
import os
import re
import sys

limit, listing, folders = 80, False, []
args = sys.argv[1:]
while args:
    a = args.pop(0)
    if a == "--max":
        limit = int(args.pop(0))
    elif a == "--list":
        listing = True
    else:
        folders.append(a)
if not folders:
    sys.exit(__doc__)


def blank(text):
    """Comments, string and character literals as spaces (newlines kept, so lines still count)."""
    pattern = re.compile(r'//[^\n]*|/\*.*?\*/|R"(?P<d>[^(\s]*)\(.*?\)(?P=d)"|"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])*\'',
                         re.S)
    return pattern.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)


def functions(text):
    """(name, first line, last line) of each function defined at namespace or class scope."""
    code = blank(text)
    # A preprocessor line is not code here (a macro's body would read as a function).
    code = re.sub(r"(?m)^[ \t]*#(?:[^\n]*\\\n)*[^\n]*", lambda m: re.sub(r"[^\n]", " ", m.group(0)), code)
    scopes = []  # for each open '{': True where it opened a function
    found, start = [], {}
    i = 0
    while i < len(code):
        ch = code[i]
        if ch == "{":
            in_function = any(scopes)
            head = code[max(0, i - 600):i]
            opens = False
            if not in_function:
                # what precedes the brace, back to the last ';', '{' or '}' at this level
                stmt = re.split(r"[;{}]", head)[-1]
                tail = re.sub(r"\s+", " ", stmt).strip()
                if re.search(r"\)\s*(?:const|noexcept|override|final|mutable|->[^()]*|:[^;]*)?\s*$", tail) \
                        and not re.match(r"(?:namespace|struct|class|union|enum)\b", tail) \
                        and "=" not in tail.split("(")[0]:
                    opens = True
                    name = re.search(r"([~\w:<>]+(?:operator\s*\S+)?)\s*\(", tail)
                    first = code.count("\n", 0, i - len(head) + len(head) - len(stmt)) + 1
                    # the signature's first non-blank line
                    lead = len(stmt) - len(stmt.lstrip())
                    first += stmt[:lead].count("\n")
                    start[len(scopes)] = (name.group(1) if name else tail[:40], first)
            scopes.append(opens)
        elif ch == "}":
            if scopes:
                opened = scopes.pop()
                if opened:
                    name, first = start.pop(len(scopes))
                    found.append((name, first, code.count("\n", 0, i) + 1))
        i += 1
    return found


long_ones = []
for folder in folders:
    for base, _, names in os.walk(folder):
        for n in sorted(names):
            if not n.endswith((".hpp", ".cpp", ".h", ".cc", ".in")):
                continue
            path = os.path.join(base, n)
            with open(path, encoding="utf-8") as f:
                for name, first, last in functions(f.read()):
                    lines = last - first + 1
                    if listing:
                        print(f"{path}:{first}: {name}: {lines} lines")
                    if lines > limit:
                        long_ones.append((lines, f"{path}:{first}: {name}: {lines} lines"))
for _, line in sorted(long_ones, reverse=True):
    print(f"function-length: over {limit} lines: {line}")
print(f"function-length: {len(long_ones)} function(s) over {limit} lines in {', '.join(folders)}")
sys.exit(1 if long_ones else 0)
