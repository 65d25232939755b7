#!/usr/bin/python3
"""Input keys for clang-tidy results (used by tools/tidy.sh, not run by hand).

clang-tidy's verdict on a source file depends on: the clang-tidy version, the .clang-tidy
configuration (its comment lines aside), the file's compile command (flags, defines,
include paths), the file's contents and the contents of every project header it reaches. The key of a file is a
SHA-256 over exactly those. tools/tidy-baseline holds, per file, the key and the list of
project headers of the last check that found the file clean; a file whose key computed
now (from the recorded header list and today's contents) differs from it is checked
again. The recorded header list is enough: for a file to reach a header it did not reach
before, the file itself or one of the headers it reached must have changed, and that
changes the key.

System headers (Eigen, yaml-cpp, spdlog, the C++ library) are not part of the key: they
are Debian's, installed by tools/setup.sh; the clang-tidy version line stands for them.

  tidy_keys.py deps   BUILD FILE...            key, file and header list, from clang -MM
  tidy_keys.py stale  BUILD BASELINE FILE...   the files whose key differs, with why
  tidy_keys.py record BUILD BASELINE KEYS CLEAN [HEADER...]
      writes BASELINE: its entries kept, those of the files in the CLEAN list (one path a
      line) replaced by their lines in KEYS (output of deps); HEADER lines start the file.
Paths are relative to the repository root (the working directory).
"""
import concurrent.futures
import hashlib
import json
import os
import shlex
import subprocess
import sys

ROOT = os.getcwd()


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def file_sha(path: str) -> str:
    try:
        with open(path, "rb") as f:
            return sha(f.read())
    except OSError:
        return "missing"


def config_sha() -> str:
    """.clang-tidy without its comment lines (a reason reworded is not a new configuration)."""
    try:
        with open(".clang-tidy", encoding="utf-8") as f:
            lines = [ln.rstrip() for ln in f if ln.strip() and not ln.lstrip().startswith("#")]
    except OSError:
        return "missing"
    return sha("\n".join(lines).encode())


def tidy_version() -> str:
    out = subprocess.run(["clang-tidy", "--version"], capture_output=True, text=True,
                         check=True).stdout
    # "Debian LLVM version 14.0.6" (the first line naming the version).
    lines = [ln.strip() for ln in out.splitlines() if "version" in ln]
    return lines[0] if lines else out.strip()


def commands(build: str) -> dict:
    """The compile command of each file (relative path -> argument list)."""
    with open(os.path.join(build, "compile_commands.json"), encoding="utf-8") as f:
        entries = json.load(f)
    out = {}
    for e in entries:
        args = e["arguments"] if "arguments" in e else shlex.split(e["command"])
        out[os.path.relpath(e["file"], ROOT)] = (e["directory"], args)
    return out


def normalized(args: list) -> str:
    """The compile command with the checkout's absolute path taken out (a clone elsewhere
    gives the same keys)."""
    return " ".join(a.replace(ROOT, "@ROOT@") for a in args)


def globals_key() -> str:
    return "tidy " + tidy_version() + "\nconfig " + config_sha() + "\n"


def key(glob: str, cmd, path: str, headers: list) -> str:
    parts = [glob, "flags " + (normalized(cmd[1]) if cmd else "none")]
    for p in [path] + headers:
        parts.append(p + " " + file_sha(p))
    return sha("\n".join(parts).encode())


def project_headers(cmd, path: str) -> list:
    """The project files the preprocessor reaches from path (clang -MM: not the system
    headers), relative to the root, sorted; the file itself left out."""
    if cmd is None:
        return []
    directory, args = cmd
    pre = []
    skip = False
    for a in args:
        if skip:
            skip = False
            continue
        if a == "-o":
            skip = True
            continue
        if a == "-c":
            continue
        pre.append(a)
    res = subprocess.run(pre + ["-MM", "-MF", "-"], cwd=directory, capture_output=True,
                         text=True, check=False)
    if res.returncode != 0:
        raise SystemExit(f"tidy_keys: clang -MM failed on {path}:\n{res.stderr}")
    body = res.stdout.replace("\\\n", " ").split(":", 1)[1]
    deps = set()
    for d in body.split():
        full = os.path.normpath(os.path.join(directory, d))
        rel = os.path.relpath(full, ROOT)
        if not rel.startswith("..") and rel != path:
            deps.add(rel)
    return sorted(deps)


def read_baseline(path: str) -> dict:
    entries = {}
    if not os.path.exists(path):
        return entries
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("file\t"):
                fields = line.rstrip("\n").split("\t")
                headers = fields[3].split() if len(fields) > 3 else []
                entries[fields[2]] = (fields[1], headers)
    return entries


def read_globals(path: str) -> dict:
    """The baseline's clang-tidy version and configuration hash."""
    out = {}
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            for line in f:
                name, _, value = line.rstrip("\n").partition("\t")
                if name in ("tidy", "config"):
                    out[name] = value
    return out


def main() -> int:
    mode, build = sys.argv[1], sys.argv[2]
    cmds = commands(build)
    glob = globals_key()
    if mode == "deps":
        files = sys.argv[3:]
        jobs = int(os.environ.get("DELTA_JOBS", "2"))
        with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
            heads = list(pool.map(lambda p: project_headers(cmds.get(p), p), files))
        for p, h in zip(files, heads):
            print(f"file\t{key(glob, cmds.get(p), p, h)}\t{p}\t{' '.join(h)}")
        return 0
    if mode == "stale":
        base = read_baseline(sys.argv[3])
        recorded = read_globals(sys.argv[3])
        now = {"tidy": tidy_version(), "config": config_sha()}
        if base and recorded != now:
            for p in sys.argv[4:]:
                print(f"{p}\tclang-tidy's version or .clang-tidy differs from the baseline's")
            return 0
        for p in sys.argv[4:]:
            if p not in base:
                print(f"{p}\tnot in the baseline (new, or not clean at its last check)")
                continue
            want, headers = base[p]
            if key(glob, cmds.get(p), p, headers) != want:
                changed = [h for h in [p] + headers if not os.path.exists(h)]
                print(f"{p}\tits contents, a header it includes, its flags or the configuration changed"
                      + (f" ({' '.join(changed)} gone)" if changed else ""))
        return 0
    if mode == "record":
        baseline, keys_file, clean_file = sys.argv[3], sys.argv[4], sys.argv[5]
        header = sys.argv[6:]
        old = {}
        if os.path.exists(baseline):
            with open(baseline, encoding="utf-8") as f:
                for line in f:
                    if line.startswith("file\t"):
                        old[line.split("\t")[2]] = line.rstrip("\n")
        with open(clean_file, encoding="utf-8") as f:
            clean = {ln.strip() for ln in f if ln.strip()}
        if read_globals(baseline) != {"tidy": tidy_version(), "config": config_sha()}:
            old = {}  # entries of another clang-tidy or configuration say nothing now
        with open(keys_file, encoding="utf-8") as f:
            for line in f:
                fields = line.rstrip("\n").split("\t")
                p = fields[2]
                headers = fields[3].split() if len(fields) > 3 else []
                if p in clean and key(glob, cmds.get(p), p, headers) == fields[1]:
                    old[p] = line.rstrip("\n")
                else:
                    if p in clean:
                        print(f"tidy: {p} changed while it was checked: not recorded",
                              file=sys.stderr)
                    old.pop(p, None)
        with open(baseline + ".tmp", "w", encoding="utf-8") as f:
            for h in header:
                f.write(h + "\n")
            f.write(f"tidy\t{tidy_version()}\n")
            f.write(f"config\t{config_sha()}\n")
            for p in sorted(old):
                f.write(old[p] + "\n")
        os.replace(baseline + ".tmp", baseline)
        return 0
    raise SystemExit(f"tidy_keys: unknown mode {mode}")


if __name__ == "__main__":
    sys.exit(main())
