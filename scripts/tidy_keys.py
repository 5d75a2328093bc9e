#!/usr/bin/env python3
"""The translation units clang-tidy checks, each with the key of its result.

  tidy_keys.py COMPILE_COMMANDS.JSON JOBS SALT_FILE PREFIX...

Prints "KEY PATH" for every project translation unit of the compilation
database under one of the PREFIXes (folders; "." for all) that git tracks.
KEY is the SHA-256 of SALT_FILE (clang-tidy's version, .clang-tidy, the header
filter: what lint.sh passes), of the TU's compile command and of its
preprocessed text (`-E -P`: the file with every header it includes, the
system's too), with the checkout's root replaced by ".", so that the same
code in another clone has the same key. A result stored under KEY is the
result of the same input: lint.sh keeps the keys of clean TUs and checks
only the TUs whose key it has not seen clean.
"""
import concurrent.futures
import hashlib
import json
import os
import shlex
import subprocess
import sys


def compile_args(entry):
    if "arguments" in entry:
        return list(entry["arguments"])
    return shlex.split(entry["command"])


def preprocess_args(args):
    """The compile command with -E -P to stdout instead of -c -o OBJ."""
    out, skip = [], False
    for arg in args:
        if skip:
            skip = False
            continue
        if arg == "-o":
            skip = True
            continue
        if arg == "-c" or arg.startswith("-o"):
            continue
        out.append(arg)
    return out + ["-E", "-P", "-o", "-"]


def key_of(root, salt, entry):
    args = compile_args(entry)
    text = subprocess.run(preprocess_args(args), cwd=entry["directory"],
                          capture_output=True, check=False)
    if text.returncode != 0:
        return None  # checked every time: clang-tidy says what is wrong
    h = hashlib.sha256(salt)
    h.update(" ".join(args).replace(root, ".").encode())
    h.update(b"\0")
    h.update(text.stdout.replace(root.encode(), b"."))
    return h.hexdigest()


def main():
    db_path, jobs, salt_path, prefixes = (sys.argv[1], int(sys.argv[2]),
                                          sys.argv[3], sys.argv[4:])
    root = os.getcwd()
    salt = open(salt_path, "rb").read()
    prefixes = [os.path.normpath(p) for p in prefixes]
    owned = set(subprocess.run(["git", "ls-files", "*.cc"], capture_output=True,
                               text=True, check=True).stdout.split())
    tus, seen = [], set()
    for entry in json.load(open(db_path)):
        path = os.path.relpath(os.path.join(entry["directory"], entry["file"]),
                               root)
        wanted = any(p == "." or path == p or path.startswith(p + "/")
                     for p in prefixes)
        if path in owned and wanted and path not in seen:
            seen.add(path)
            tus.append((path, entry))
    with concurrent.futures.ThreadPoolExecutor(max(1, jobs)) as pool:
        keys = pool.map(lambda tu: key_of(root, salt, tu[1]), tus)
        for (path, _), key in zip(tus, keys):
            print(key or "none", path)


if __name__ == "__main__":
    main()
