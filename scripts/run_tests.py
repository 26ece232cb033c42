#!/usr/bin/env python3
"""Runs the workspace's test binaries two at a time, as `cargo test` would run them one by one.

`cargo test` runs each test binary after the previous one has finished, so a binary whose tests
wait on child processes and clocks (the fault and end-to-end tests) leaves a core idle. This
script asks cargo for the binaries it built (`cargo test --no-run --message-format=json`, the
same build, so nothing is compiled twice), runs them in a pool of `--jobs` (default: the number
of CPUs) with the working directory and `CARGO_*` variables cargo gives them, prints each one's
output in one piece when it ends, and exits non-zero if any failed. Arguments after `--` go to
every binary (for example `--ignored`). Doctests are not binaries: `--also "cargo test --doc"`
runs a command as one more job of the pool (it starts first).

Usage: scripts/run_tests.py [--jobs N] [--also CMD]... [cargo test arguments...] [-- binary arguments...]
"""

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor


def built_tests(cargo_args):
    """The test executables `cargo test --no-run` built: (package, target, kind, path, dir)."""
    out = subprocess.run(
        ["cargo", "test", "--no-run", "--message-format=json-render-diagnostics", *cargo_args],
        stdout=subprocess.PIPE,
        check=True,
        text=True,
    ).stdout
    tests = []
    for line in out.splitlines():
        if not line.startswith("{"):
            continue
        msg = json.loads(line)
        if msg.get("reason") != "compiler-artifact" or not msg.get("executable"):
            continue
        if not msg["profile"]["test"]:
            continue  # a binary built for the integration tests, not a test harness
        if msg["target"]["kind"][0] == "bench":
            continue  # built to be linted; `cargo bench` runs them (setup alone is 35 CPU-s here)
        package = msg["package_id"]
        name = msg["target"]["name"]
        kind = msg["target"]["kind"][0]
        tests.append((package, name, kind, msg["executable"], os.path.dirname(msg["manifest_path"])))
    return tests


def package_name(package_id):
    """`name` of a package id in either cargo format (`path+file:///…#name@1.0` or `name 1.0 (…)`)."""
    if "#" in package_id:
        tail = package_id.rsplit("#", 1)[1]
        return tail.split("@", 1)[0] if "@" in tail else os.path.basename(package_id.split("#")[0])
    return package_id.split(" ", 1)[0]


def main():
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--also", action="append", default=[])
    parser.add_argument("-h", "--help", action="store_true")
    known, rest = parser.parse_known_args()
    if known.help:
        print(__doc__)
        return 0
    if "--" in rest:
        split = rest.index("--")
        cargo_args, binary_args = rest[:split], rest[split + 1 :]
    else:
        cargo_args, binary_args = rest, []

    build_started = time.monotonic()
    tests = built_tests(cargo_args)
    print(f"     Built {len(tests)} test binaries in {time.monotonic() - build_started:.0f} s", flush=True)
    # Integration tests first: they hold the long end-to-end and fault tests, and the pool
    # finishes soonest when the long jobs start first.
    tests.sort(key=lambda t: (t[2] != "test", t[3]))
    tests[:0] = [("command", cmd, "command", cmd, os.getcwd()) for cmd in known.also]
    sysroot = subprocess.run(["rustc", "--print", "sysroot"], stdout=subprocess.PIPE, text=True).stdout.strip()

    def run(test):
        package, name, kind, exe, cwd = test
        if kind == "command":
            started = time.monotonic()
            proc = subprocess.run(exe, shell=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            return test, proc.returncode, proc.stdout, time.monotonic() - started
        env = dict(os.environ)
        env["CARGO_MANIFEST_DIR"] = cwd
        env["CARGO_PKG_NAME"] = package_name(package)
        env["CARGO_CRATE_NAME"] = name.replace("-", "_")
        libs = [os.path.dirname(exe), os.path.join(sysroot, "lib")]
        env["LD_LIBRARY_PATH"] = os.pathsep.join(libs + [env.get("LD_LIBRARY_PATH", "")])
        started = time.monotonic()
        proc = subprocess.run(
            [exe, *binary_args], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        return test, proc.returncode, proc.stdout, time.monotonic() - started

    failed = []
    pool_started = time.monotonic()
    with ThreadPoolExecutor(max_workers=max(1, known.jobs)) as pool:
        for test, code, output, seconds in pool.map(run, tests):
            package, name, kind, exe, _ = test
            if kind == "command":
                label = name
                print(f"     Running {name} in {seconds:.1f} s", flush=True)
            else:
                label = f"{package_name(package)} {kind} {name}"
                print(f"     Running {label} ({os.path.basename(exe)}) in {seconds:.1f} s", flush=True)
            sys.stdout.write(output)
            if code != 0:
                failed.append(label)
    print(f"     Ran the pool in {time.monotonic() - pool_started:.0f} s", flush=True)
    if failed:
        print("failed: " + ", ".join(failed), file=sys.stderr)
        return 1
    print(f"{len(tests) - len(known.also)} test binaries passed" + (f", and {len(known.also)} command{'s' if len(known.also) > 1 else ''}" if known.also else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
