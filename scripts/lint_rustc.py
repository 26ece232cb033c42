#!/usr/bin/env python3
"""The test build's rustc for the workspace's own crates: clippy's lints and rustdoc's checks.

scripts/test.sh sets `RUSTC_WORKSPACE_WRAPPER` to this script, so cargo runs it as
`lint_rustc.py RUSTC ARGS...` for each crate of the workspace (never for a dependency). It
compiles with clippy-driver, which is rustc with clippy's lints on top (the same output; the lint
levels come from `CLIPPY_ARGS`, as `cargo clippy` passes them). Then, for a library or a
package's main binary compiled outside a test harness (what `cargo doc --workspace --no-deps`
documents), it runs rustdoc on the same source with the same crate name, edition, cfgs, lint
levels and dependencies (this build's rmeta files), warnings as errors, and records the crate
in `<target>/doc-check/<crate>.documented` (the script checks every documented target is there).

Why: `cargo clippy` and `cargo doc` type-check every dependency a second time, in check mode,
which the test build cannot share. On 2 cores that was 504 CPU-s of 668 for clippy (cargo
--timings, 2026-12-17); here the test build's dependencies serve all three.

A rustc flag this script does not know stops the build: a silently dropped flag could change
what rustdoc checks.
"""

import json
import os
import shutil
import subprocess
import sys

# rustc flags rustdoc takes as they are, each followed by a value (or joined with `=`).
KEEP_WITH_VALUE = {
    "--crate-name", "--edition", "--crate-type", "--cfg", "--check-cfg", "-L", "--extern",
    "--cap-lints", "--target", "--sysroot",
    "-W", "-A", "-D", "-F", "--warn", "--allow", "--deny", "--forbid", "--force-warn",
}
# rustc flags that only concern code generation or where rustc writes: rustdoc has no use for them.
DROP_WITH_VALUE = {"--emit", "--out-dir", "--error-format", "--json", "-o", "-l", "--diagnostic-width"}
DOCUMENTED_TYPES = ("lib", "rlib", "proc-macro", "dylib", "cdylib", "staticlib", "bin")


def split_flag(arg):
    """(`--flag`, value) for `--flag=value` and `-Cvalue`; (arg, None) otherwise."""
    if arg.startswith("--") and "=" in arg:
        flag, value = arg.split("=", 1)
        return flag, value
    if len(arg) > 2 and arg[0] == "-" and arg[1] != "-" and arg[1] in "CWADFLZl":
        return arg[:2], arg[2:]
    return arg, None


def rustdoc_args(args):
    """The rustdoc arguments for a rustc invocation: (arguments, crate name, crate types, source)."""
    out, crate_name, crate_types, source = [], None, [], None
    error_format_json = False
    i = 0
    while i < len(args):
        flag, value = split_flag(args[i])
        takes_value = flag in KEEP_WITH_VALUE or flag in DROP_WITH_VALUE or flag in ("-C", "-Z", "--codegen")
        if takes_value and value is None:
            i += 1
            if i >= len(args):
                sys.exit(f"lint_rustc.py: {flag} without a value")
            value = args[i]
        i += 1
        if flag == "--crate-name":
            crate_name = value
        if flag == "--crate-type":
            crate_types.extend(value.split(","))
            continue  # added once below: rustdoc documents one crate type
        if flag == "--error-format":
            error_format_json = value == "json"
        if flag in KEEP_WITH_VALUE:
            out += [flag, value]
        elif flag in ("-C", "--codegen"):
            if value.startswith("metadata="):
                out += ["-C", value]
        elif flag in DROP_WITH_VALUE or flag == "-Z":
            pass
        elif not flag.startswith("-") and flag.endswith(".rs") and source is None:
            source = flag
            out.append(flag)
        elif flag == "--test":
            return None, crate_name, crate_types, source
        else:
            sys.exit(f"lint_rustc.py: unknown rustc argument {args[i - 1]!r}: teach this script what rustdoc does with it")
    if error_format_json:
        out += ["--error-format=json", "--json=diagnostic-rendered-ansi"]
    return out, crate_name, crate_types, source


def documented(crate_name, crate_types, source):
    """Whether `cargo doc --workspace --no-deps` documents this crate: libraries, and the binaries
    in `src/` (not build scripts, examples, benchmarks or fuzz targets)."""
    if crate_name is None or source is None or crate_name.startswith("build_script_"):
        return False
    if "bin" in crate_types:
        parts = source.replace(os.sep, "/").split("/")
        return source.endswith("src/main.rs") or (len(parts) >= 3 and parts[-3:-1] == ["src", "bin"])
    return any(t in DOCUMENTED_TYPES for t in crate_types)


def target_dir(args):
    """The target directory: the parent of `<target>/<profile>/deps`, rustc's `--out-dir`."""
    for i, arg in enumerate(args):
        flag, value = split_flag(arg)
        if flag == "--out-dir":
            out_dir = value if value is not None else args[i + 1]
            return os.path.dirname(os.path.dirname(os.path.abspath(out_dir)))
    return os.path.abspath("target")


def expect_documented(target):
    """Exits non-zero unless every target `cargo doc --workspace --no-deps` documents has a record
    in `<target>/doc-check`: a crate this build never compiled outside a test harness would
    otherwise go unchecked without a word."""
    meta = json.loads(
        subprocess.run(
            ["cargo", "metadata", "--no-deps", "--format-version", "1"], stdout=subprocess.PIPE, check=True, text=True
        ).stdout
    )
    members = set(meta["workspace_members"])
    wanted = set()
    for package in meta["packages"]:
        if package["id"] not in members:
            continue
        libs = {t["name"] for t in package["targets"] if "bin" not in t["kind"] and t["doc"]}
        for t in package["targets"]:
            documents = t["doc"] and any(k in DOCUMENTED_TYPES for k in t["kind"])
            # cargo documents a binary only if no library of its package has its name.
            if documents and not ("bin" in t["kind"] and t["name"] in libs):
                wanted.add(t["name"].replace("-", "_"))
    check_dir = os.path.join(target, "doc-check")
    have = {f.removesuffix(".documented") for f in os.listdir(check_dir)} if os.path.isdir(check_dir) else set()
    missing = sorted(wanted - have)
    if missing:
        print(f"lint_rustc.py: rustdoc never checked {', '.join(missing)}", file=sys.stderr)
        return 1
    print(f"rustdoc checked the {len(wanted)} documented targets of the workspace")
    return 0


SELF_TEST_CASES = [
    # (name, lib.rs, the message the build must fail with; None: it must pass)
    ("clean", "//! A probe.\n\n/// One.\npub fn one() -> u8 {\n    1\n}\n", None),
    ("clippy", "//! A probe.\n\n/// One.\npub fn one() -> Option<u8> {\n    Some(1).map(|x| x)\n}\n", "map_identity"),
    ("rustdoc", "//! A probe.\n\n/// See [`Nowhere`].\npub fn one() -> u8 {\n    1\n}\n", "unresolved link"),
    ("rustc", "//! A probe.\n\n/// One.\npub fn one() -> u8 {\n    let unused = 2;\n    1\n}\n", "unused variable"),
]


def self_test():
    """Builds a one-file crate through this wrapper four times: clean, with a clippy lint, a broken
    intra-doc link and a rustc warning. Exits non-zero unless only the clean one builds, so a
    change of cargo's or clippy's interface cannot turn the lint step into a silent pass."""
    import tempfile

    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        crate = os.path.join(tmp, "probe")
        os.makedirs(os.path.join(crate, "src"))
        with open(os.path.join(crate, "Cargo.toml"), "w") as f:
            f.write('[package]\nname = "probe"\nversion = "0.1.0"\nedition = "2024"\n\n[workspace]\n')
        env = dict(os.environ, RUSTC_WORKSPACE_WRAPPER=os.path.abspath(__file__), CARGO_TARGET_DIR=os.path.join(tmp, "target"))
        env.setdefault("CLIPPY_ARGS", "-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__")
        for name, source, expected in SELF_TEST_CASES:
            with open(os.path.join(crate, "src", "lib.rs"), "w") as f:
                f.write(source)
            proc = subprocess.run(["cargo", "build", "--quiet"], cwd=crate, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            if expected is None and proc.returncode != 0:
                failures.append(f"{name}: the clean crate failed to build:\n{proc.stdout}")
            elif expected is not None and (proc.returncode == 0 or expected not in proc.stdout):
                failures.append(f"{name}: wanted a failure naming {expected!r}, got exit {proc.returncode}:\n{proc.stdout}")
    for failure in failures:
        print(f"lint_rustc.py --self-test: {failure}", file=sys.stderr)
    if not failures:
        print(f"lint_rustc.py --self-test: {len(SELF_TEST_CASES)} probes built as expected")
    return 1 if failures else 0


def main():
    if sys.argv[1:2] == ["--expect-documented"]:
        return expect_documented(sys.argv[2])
    if sys.argv[1:2] == ["--self-test"]:
        return self_test()
    rustc, args = sys.argv[1], sys.argv[2:]
    # cargo asks rustc for its version and cfgs with arguments that compile nothing.
    if any(a in ("-vV", "--version", "-V") or a.startswith("--print") for a in args) or "-" in args:
        os.execvp(rustc, [rustc, *args])
    driver = os.environ.get("CLIPPY_DRIVER") or shutil.which("clippy-driver") or sys.exit(
        "lint_rustc.py: no clippy-driver (rustup component add clippy)"
    )
    # close_fds=False: the compiler joins cargo's jobserver through inherited descriptors.
    compiled = subprocess.run([driver, rustc, *args], close_fds=False).returncode
    if compiled != 0:
        return compiled
    doc, crate_name, crate_types, source = rustdoc_args(args)
    if doc is None or not documented(crate_name, crate_types, source):
        return 0
    crate_type = next(t for t in ("lib", "rlib", "proc-macro", "bin") + DOCUMENTED_TYPES if t in crate_types)
    check_dir = os.path.join(target_dir(args), "doc-check")
    # One output directory per crate: rustdocs run in parallel and share their static files.
    out_dir = os.path.join(check_dir, crate_name)
    rustdoc = os.path.join(os.path.dirname(rustc), "rustdoc") if os.path.dirname(rustc) else "rustdoc"
    cmd = [rustdoc, *doc, "--crate-type", crate_type, "-o", out_dir, "-D", "warnings"]
    if os.environ.get("CARGO_PKG_VERSION"):
        cmd += ["--crate-version", os.environ["CARGO_PKG_VERSION"]]
    checked = subprocess.run(cmd, close_fds=False).returncode
    if checked == 0:
        os.makedirs(check_dir, exist_ok=True)
        with open(os.path.join(check_dir, f"{crate_name}.documented"), "w") as f:
            f.write(source + "\n")
    return checked


if __name__ == "__main__":
    sys.exit(main())
