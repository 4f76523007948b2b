#!/usr/bin/env python
"""Mutation testing of hisride's physics modules with cosmic-ray.

    python tools/mutation.py [--modules road ride ...] [--max-mutants N]
                             [--seed S] [--jobs J] [--rerun previous.json]
                             [--output result.json]

Not part of .ci/run (too slow).  Needs ``pip install cosmic-ray`` in the dev
environment; it is not a runtime dependency of hisride.

How it works:

* The committed tree (``git archive HEAD``) is unpacked into a scratch copy
  (one per job), overlaid with the working-tree versions of the files named
  by ``--overlay`` (default: tests/test_physics_checks.py), so that mutants
  never touch the work tree nor the editable install, and other people's
  uncommitted edits do not leak into the run.
* For each group of tools/mutation.toml, cosmic-ray enumerates every mutant of
  the group's modules (``cosmic-ray init``); a seeded sample of at most
  ``--max-mutants`` mutants over all groups is kept (the others are marked
  skipped in the session), and ``cosmic-ray exec`` runs the group's own fast
  test files (plus the module doctests and the common tests) against each,
  with ``pytest -x`` and a per-mutant timeout (3x the baseline run, at least
  ``--timeout`` seconds).  A timeout counts as killed.
* Mutants listed in tools/mutation_equivalents.toml (module, operator,
  source line, column, reason) are reported as ``equivalent`` without being
  run and are excluded from the score.
* The result is printed as JSON: the score (killed / (killed + survived)),
  per-group counts, and every survivor with module, line, column, function,
  operator, the original and mutated line, and its status.

``--rerun previous.json`` runs only the mutants that survived in a previous
result (matched by module, operator, source line and column, so it is robust
to edits elsewhere in the file).
"""

from __future__ import annotations

import argparse
import difflib
import io
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
import threading
import time
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
CONFIG = Path(__file__).resolve().with_name("mutation.toml")
EQUIVALENTS = Path(__file__).resolve().with_name("mutation_equivalents.toml")


def _cosmic_ray():
    try:
        from cosmic_ray.work_db import WorkDB, use_db
        from cosmic_ray.work_item import WorkerOutcome, WorkResult
    except ImportError:
        sys.exit("tools/mutation.py needs cosmic-ray: python -m pip install cosmic-ray")
    return WorkDB, use_db, WorkerOutcome, WorkResult


def _cr_version():
    from importlib.metadata import version
    return version("cosmic-ray")


def _cr_command():
    exe = Path(sys.executable).with_name("cosmic-ray")
    if exe.exists():
        return [str(exe)]
    found = shutil.which("cosmic-ray")
    if found:
        return [found]
    return [sys.executable, "-c", "import sys; from cosmic_ray.cli import main; sys.exit(main())"]


def make_copy(dest: Path, overlay: list[str]) -> None:
    """Unpack HEAD into dest and overlay the given working-tree files."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", "HEAD"], check=True,
                          capture_output=True).stdout
    dest.mkdir(parents=True)
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(dest, filter="data") if hasattr(tarfile, "data_filter") else tar.extractall(dest)
    for rel in overlay:
        src = ROOT / rel
        if src.exists():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def test_command(tests: list[str], modules: list[str]) -> str:
    # The copy comes first on sys.path (python -m puts the cwd first), so the
    # mutated hisride is imported, not the editable install.
    return " ".join([sys.executable, "-m", "pytest", "-x", "-q", "--no-header",
                     "-p", "no:randomly", *tests, *modules])


def load_equivalents() -> list[dict]:
    if not EQUIVALENTS.exists():
        return []
    with open(EQUIVALENTS, "rb") as fh:
        return tomllib.load(fh).get("equivalent", [])


_TEXT: dict = {}


def _text(path: Path) -> str:
    if path not in _TEXT:
        _TEXT[path] = path.read_text()
    return _TEXT[path]


def describe(item, copy_root: Path, full: bool = False) -> dict:
    """Module, line, column, operator and source line of a work item (and,
    when full, the mutated line)."""
    (mutation,) = item.mutations
    module = str(mutation.module_path)
    lines = _text(copy_root / module).splitlines()
    line, col = mutation.start_pos
    src = lines[line - 1].strip() if line - 1 < len(lines) else ""
    desc = {"module": module, "line": line, "col": col,
            "function": mutation.definition_name,
            "operator": mutation.operator_name, "occurrence": mutation.occurrence,
            "source": src}
    if full:
        desc["mutation"] = mutated_line(copy_root, desc, mutation.operator_args)
    return desc


def mutated_line(copy_root: Path, desc: dict, operator_args=None) -> str:
    """The mutated source line(s) of a described mutant."""
    import cosmic_ray.plugins
    from cosmic_ray.mutating import mutate_code
    code = _text(copy_root / desc["module"])
    operator = cosmic_ray.plugins.get_operator(desc["operator"])(**(operator_args or {}))
    mutated = mutate_code(code, operator, desc["occurrence"])
    if mutated is None:
        return ""
    new, old = mutated.splitlines(), code.splitlines()
    for op in difflib.SequenceMatcher(a=old, b=new, autojunk=False).get_opcodes():
        if op[0] != "equal":
            return " / ".join(s.strip() for s in new[op[3]:op[4]]) or "(line removed)"
    return ""


def matches(desc: dict, entry: dict, copy_root: Path) -> bool:
    """Whether a described mutant is the one an entry (equivalent or previous
    survivor) names: same module, operator, source line, column and mutated
    line.  An equivalents entry may instead give ``operator_prefix``,
    ``source_regex`` and ``mutation_regex`` (a class of mutants, e.g. an
    operator inside a type annotation); ``module`` may then be omitted."""
    if "module" in entry and desc["module"] != entry["module"]:
        return False
    if "operator" in entry and desc["operator"] != entry["operator"]:
        return False
    if "operator_prefix" in entry and not desc["operator"].startswith(entry["operator_prefix"]):
        return False
    if "source" in entry and desc["source"] != entry["source"].strip():
        return False
    if "source_regex" in entry and not re.search(entry["source_regex"], desc["source"]):
        return False
    if "col" in entry and int(entry["col"]) != desc["col"]:
        return False
    if "mutation" not in entry and "mutation_regex" not in entry:
        return True
    if "mutation" not in desc:
        desc["mutation"] = mutated_line(copy_root, desc)
    if "mutation" in entry and entry["mutation"].strip() != desc["mutation"]:
        return False
    return "mutation_regex" not in entry or bool(re.search(entry["mutation_regex"], desc["mutation"]))


def run_group(name, group, common, items_keep, copy_root: Path, args, log) -> dict:
    """Run one group's sampled mutants in copy_root with cosmic-ray."""
    WorkDB, use_db, WorkerOutcome, WorkResult = _cosmic_ray()
    sessions = copy_root / ".mutation"
    cfg_path = sessions / f"{name}.toml"
    db_path = sessions / f"{name}.sqlite"
    tests = list(group["tests"]) + [t for t in common if (copy_root / t).exists()]
    cmd = test_command(tests, group["modules"])

    t0 = time.monotonic()
    base = subprocess.run(cmd.split(), cwd=copy_root, capture_output=True, text=True,
                          env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    baseline = time.monotonic() - t0
    if base.returncode != 0:
        return {"group": name, "error": "baseline tests fail on the unmutated copy",
                "output": base.stdout[-3000:]}
    timeout = max(args.timeout, 3.0 * baseline)
    cfg_path.write_text(
        "[cosmic-ray]\n"
        f"module-path = {json.dumps(group['modules'])}\n"
        f"timeout = {timeout:.1f}\n"
        "excluded-modules = []\n"
        f"test-command = {json.dumps(cmd)}\n\n"
        "[cosmic-ray.distributor]\nname = \"local\"\n")
    keep_ids = items_keep
    with use_db(str(db_path), WorkDB.Mode.open) as db:
        skipped = [it.job_id for it in db.work_items if it.job_id not in keep_ids]
        if skipped:
            db.set_multiple_results(skipped, WorkResult(worker_outcome=WorkerOutcome.SKIPPED))
    log(f"[{name}] {len(keep_ids)} mutants, baseline {baseline:.1f} s, timeout {timeout:.0f} s")
    t0 = time.monotonic()
    subprocess.run(_cr_command() + ["exec", str(cfg_path), str(db_path)], cwd=copy_root,
                   check=True, capture_output=True)
    elapsed = time.monotonic() - t0
    log(f"[{name}] done in {elapsed:.0f} s")
    out = []
    with use_db(str(db_path), WorkDB.Mode.open) as db:
        for item, result in db.completed_work_items:
            if item.job_id not in keep_ids:
                continue
            desc = describe(item, copy_root, full=True)
            if result.worker_outcome == WorkerOutcome.NORMAL:
                status = str(result.test_outcome.value)
                if status == "killed" and (result.output or "").strip() == "timeout":
                    status = "timeout"
            else:
                status = str(result.worker_outcome.value)
            desc["status"] = status
            out.append(desc)
    return {"group": name, "baseline_s": round(baseline, 1), "timeout_s": round(timeout, 1),
            "elapsed_s": round(elapsed, 1), "mutants": out}


def main(argv=None) -> int:
    with open(CONFIG, "rb") as fh:
        config = tomllib.load(fh)
    groups = config["groups"]
    common = config.get("common", {}).get("tests", [])
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--modules", nargs="+", choices=sorted(groups), default=sorted(groups),
                   help="groups of tools/mutation.toml to mutate (default: all)")
    p.add_argument("--max-mutants", type=int, default=None,
                   help="seeded random sample of at most N mutants over the chosen groups")
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--jobs", type=int, default=1, help="parallel scratch copies (default 1)")
    p.add_argument("--timeout", type=float, default=30.0,
                   help="minimum per-mutant timeout in seconds (default 30; else 3x baseline)")
    p.add_argument("--rerun", type=Path, help="run only the survivors of this previous JSON result")
    p.add_argument("--overlay", nargs="*", default=["tests/test_physics_checks.py"],
                   help="working-tree files copied over HEAD in the scratch copy")
    p.add_argument("--output", type=Path, help="also write the JSON result to this file")
    p.add_argument("--keep", action="store_true", help="keep the scratch copies")
    args = p.parse_args(argv)
    WorkDB, use_db, WorkerOutcome, WorkResult = _cosmic_ray()

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    # The commit mutated is HEAD when the copies are made (not when the run ends:
    # someone may commit meanwhile).
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"],
                            capture_output=True, text=True).stdout.strip()
    scratch = Path(tempfile.mkdtemp(prefix="hisride-mutation-"))
    try:
        copies = []
        for j in range(max(1, args.jobs)):
            c = scratch / f"copy{j}"
            make_copy(c, args.overlay)
            (c / ".mutation").mkdir()
            copies.append(c)
        # Enumerate every mutant of every chosen group (cosmic-ray init).
        all_items = []  # (group, job_id, description)
        for name in args.modules:
            group = groups[name]
            cfg = copies[0] / ".mutation" / f"{name}.toml"
            cfg.write_text("[cosmic-ray]\n"
                           f"module-path = {json.dumps(group['modules'])}\n"
                           "timeout = 60.0\nexcluded-modules = []\n"
                           "test-command = \"false\"\n\n"
                           "[cosmic-ray.distributor]\nname = \"local\"\n")
            db_path = copies[0] / ".mutation" / f"{name}.sqlite"
            subprocess.run(_cr_command() + ["init", str(cfg), str(db_path)], cwd=copies[0],
                           check=True, capture_output=True)
            with use_db(str(db_path), WorkDB.Mode.open) as db:
                items = sorted(db.work_items, key=lambda it: (str(it.mutations[0].module_path),
                               it.mutations[0].operator_name, it.mutations[0].occurrence))
            for it in items:
                all_items.append((name, it.job_id, describe(it, copies[0])))
            for c in copies[1:]:
                shutil.copy2(db_path, c / ".mutation" / db_path.name)
        total = len(all_items)
        equivalents = load_equivalents()
        equivalent, candidates = [], []
        for entry in all_items:
            eq = next((e for e in equivalents if matches(entry[2], e, copies[0])), None)
            if eq is not None:
                equivalent.append({**entry[2], "status": "equivalent", "reason": eq["reason"]})
            else:
                candidates.append(entry)
        if args.rerun:
            previous = json.loads(args.rerun.read_text())
            wanted = previous.get("survivors", [])
            candidates = [c for c in candidates if any(matches(c[2], w, copies[0]) for w in wanted)]
            equivalent = [e for e in equivalent if any(matches(e, w, copies[0]) for w in wanted)]
            log(f"rerun: {len(candidates)} of {len(wanted)} previous survivors found")
        sample = candidates
        if args.max_mutants is not None and len(candidates) > args.max_mutants:
            sample = random.Random(args.seed).sample(candidates, args.max_mutants)
        log(f"{total} mutants in {', '.join(args.modules)}; running {len(sample)} "
            f"({len(equivalent)} listed as equivalent)")

        # Distribute the groups over the copies, largest first.
        per_group = {name: {j for g, j, _ in sample if g == name} for name in args.modules}
        order = sorted((n for n in args.modules if per_group[n]), key=lambda n: -len(per_group[n]))
        bins = [[] for _ in copies]
        loads = [0] * len(copies)
        for n in order:
            k = loads.index(min(loads))
            bins[k].append(n)
            loads[k] += len(per_group[n])
        results, errors = [], []

        def worker(k):
            for n in bins[k]:
                try:
                    results.append(run_group(n, groups[n], common, per_group[n], copies[k], args, log))
                except Exception as exc:  # noqa: BLE001 (reported in the JSON)
                    errors.append({"group": n, "error": repr(exc)})

        threads = [threading.Thread(target=worker, args=(k,)) for k in range(len(copies))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        if not args.keep:
            shutil.rmtree(scratch, ignore_errors=True)
        else:
            log(f"scratch copies kept in {scratch}")

    mutants = [m for r in results for m in r.get("mutants", [])]
    errors += [r for r in results if "error" in r]
    counts = {}
    for m in mutants:
        counts[m["status"]] = counts.get(m["status"], 0) + 1
    killed = counts.get("killed", 0) + counts.get("timeout", 0)
    survived = counts.get("survived", 0)
    per_group = {}
    for r in results:
        if "mutants" in r:
            c = {}
            for m in r["mutants"]:
                c[m["status"]] = c.get(m["status"], 0) + 1
            k = c.get("killed", 0) + c.get("timeout", 0)
            s = c.get("survived", 0)
            per_group[r["group"]] = {**c, "score": round(k / (k + s), 4) if k + s else None,
                                     "baseline_s": r["baseline_s"], "timeout_s": r["timeout_s"],
                                     "elapsed_s": r["elapsed_s"]}
    key = lambda m: (m["module"], m["line"], m["col"], m["operator"])  # noqa: E731
    report = {
        "tool": f"cosmic-ray {_cr_version()}",
        "commit": commit,
        "groups": args.modules, "seed": args.seed, "max_mutants": args.max_mutants,
        "rerun": str(args.rerun) if args.rerun else None,
        "total_mutants": total, "run": len(mutants), "counts": counts,
        "score": round(killed / (killed + survived), 4) if killed + survived else None,
        "per_group": per_group,
        "survivors": sorted((m for m in mutants if m["status"] == "survived"), key=key),
        "not_run": sorted((m for m in mutants if m["status"] not in
                           ("killed", "timeout", "survived")), key=key),
        "equivalent": sorted(equivalent, key=key),
        "errors": errors,
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.output:
        args.output.write_text(text + "\n")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
