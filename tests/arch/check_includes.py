#!/usr/bin/env python3
"""Checks that includes in src/ follow the layering of STYLE.md ("Dependencies point one way").

Every target gets src/ as an include directory, so the compiler accepts any include; this
check is what keeps the layers. A module is a folder of src/ (core, net, fusion, record, hub,
server, app) or one plug-in folder (trackers/<name>, outputs/<name>). An include of another
module is allowed when both hold:
  1. the layering allows it (LAYERS below: core includes only core, net core, libraries
     nothing above them, plug-ins no host layer and no other plug-in by default), and
  2. the including module's CMake targets link the included module's targets (directly or
     transitively: mh_add_tracker(... DEPENDS ...), target_link_libraries), so a plug-in
     reaches another plug-in's folder only through a declared dependency
     (azure_kinect_json -> mh_azure_kinect_common in trackers/azure_kinect).

Prints one line per violation, "path:line: message", and exits 1 if there is any.
Usage: check_includes.py [--root DIR]   |   check_includes.py --self-test
"""

import argparse
import os
import re
import sys
import tempfile

LIBRARIES = ["core", "net", "fusion", "record", "hub", "server", "app"]
PLUGIN_KINDS = ["trackers", "outputs"]
PLUGIN = "<plug-in>"  # stands for any plug-in folder in LAYERS

# What each layer may include besides itself (rule 1). Plug-in folders are never included by
# hub/server/app: the registry is generated from mh_add_tracker()/mh_add_output() calls.
LAYERS = {
    "core": set(),
    "net": {"core"},
    "fusion": {"core", "net"},
    "record": {"core", "net"},
    PLUGIN: {"core", "net", "fusion", "record", PLUGIN},
    "hub": {"core", "net", "fusion", "record"},
    "server": {"core", "net", "fusion", "record", "hub"},
    "app": {"core", "net", "fusion", "record", "hub", "server"},
}

# Known violations kept on purpose: (including file relative to the root, included path,
# why). None today; an entry here must say why and what would remove it.
EXCEPTIONS = []

INCLUDE_RE = re.compile(r'^\s*#\s*include\s*([<"])([^">]+)[">]')
SOURCE_EXT = (".hpp", ".h", ".cpp", ".cc", ".ipp", ".inl")


def module_of(rel):
    """Module of a path relative to src/ ("trackers/natnet/x.hpp" -> "trackers/natnet")."""
    parts = rel.replace(os.sep, "/").split("/")
    if parts[0] in PLUGIN_KINDS and len(parts) >= 3:
        return parts[0] + "/" + parts[1]
    if parts[0] in LIBRARIES and len(parts) >= 2:
        return parts[0]
    return None


def layer_of(module):
    return PLUGIN if module.split("/")[0] in PLUGIN_KINDS else module


def cmake_commands(text):
    """(command, [arguments]) for every command call in a CMake file (comments stripped)."""
    text = re.sub(r"#[^\n]*", "", text)
    for m in re.finditer(r"\b([A-Za-z_][A-Za-z0-9_]*)\s*\(([^()]*)\)", text):
        yield m.group(1).lower(), m.group(2).split()


def cmake_graph(src):
    """target -> module, and target -> linked targets, from every CMakeLists.txt under src/."""
    owner, links = {}, {}
    plugin_cmds = {"mh_add_tracker": "tracker", "mh_add_output": "output", "mh_add_processor": "processor"}
    for dirpath, _, files in os.walk(src):
        if "CMakeLists.txt" not in files:
            continue
        module = module_of(os.path.relpath(os.path.join(dirpath, "x"), src))
        if module is None:
            continue
        with open(os.path.join(dirpath, "CMakeLists.txt"), encoding="utf-8") as f:
            text = f.read()
        for cmd, args in cmake_commands(text):
            if not args:
                continue
            if cmd == "add_library":
                owner[args[0]] = module
            elif cmd in plugin_cmds:
                target = "mh_%s_%s" % (plugin_cmds[cmd], args[0])
                owner[target] = module
                deps = args[args.index("DEPENDS") + 1:] if "DEPENDS" in args else []
                links.setdefault(target, set()).update(["mh_core"] + deps)
            elif cmd == "target_link_libraries":
                deps = [a for a in args[1:] if a not in ("PUBLIC", "PRIVATE", "INTERFACE")]
                links.setdefault(args[0], set()).update(deps)
    # mh_plugins (cmake/MotionHub.cmake, generated registry) links every plug-in.
    links.setdefault("mh_plugins", set()).update(t for t in owner if re.match(r"mh_(tracker|output|processor)_", t))
    return owner, links


def reachable_modules(owner, links):
    """module -> modules its targets link, transitively (rule 2)."""
    reach = {}
    for target, module in owner.items():
        seen, todo = set(), [target]
        while todo:
            t = todo.pop()
            if t in seen:
                continue
            seen.add(t)
            todo.extend(d for d in links.get(t, ()) if "${" not in d)
        reach.setdefault(module, set()).update(owner[t] for t in seen if t in owner)
    return reach


def resolve(src, including, kind, path):
    """The included file relative to src/, or None for a system or third-party header."""
    if kind == '"':
        local = os.path.normpath(os.path.join(os.path.dirname(including), path))
        if os.path.isfile(local) and os.path.dirname(local) != os.path.dirname(including):
            rel = os.path.relpath(local, src)
            if not rel.startswith(".."):
                return rel  # a relative include such as "../natnet/natnet_protocol.hpp"
    if module_of(path) and os.path.isfile(os.path.join(src, path)):
        return path
    if kind == '"' and module_of(path) and not os.path.exists(os.path.join(src, path)):
        return path  # a project path that does not exist is still checked by its folder
    return None


def check(root):
    src = os.path.join(root, "src")
    owner, links = cmake_graph(src)
    reach = reachable_modules(owner, links)
    allowed_exceptions = {(f, inc) for f, inc, _ in EXCEPTIONS}
    problems = []
    for dirpath, _, files in sorted(os.walk(src)):
        for name in sorted(files):
            if not name.endswith(SOURCE_EXT):
                continue
            path = os.path.join(dirpath, name)
            rel = os.path.relpath(path, src)
            module = module_of(rel)
            if module is None:
                continue
            with open(path, encoding="utf-8", errors="replace") as f:
                lines = f.readlines()
            for lineno, line in enumerate(lines, 1):
                m = INCLUDE_RE.match(line)
                if not m:
                    continue
                target = resolve(src, path, m.group(1), m.group(2))
                if target is None:
                    continue
                other = module_of(target)
                if other is None or other == module:
                    continue
                shown = os.path.relpath(path, root)
                if (shown, m.group(2)) in allowed_exceptions:
                    continue
                layer, other_layer = layer_of(module), layer_of(other)
                where = "%s:%d: %s includes \"%s\"" % (shown, lineno, module, m.group(2))
                if other_layer not in LAYERS[layer]:
                    may = "only " + ", ".join(sorted(LAYERS[layer])) if LAYERS[layer] else "no other module"
                    problems.append("%s: %s may include %s (STYLE.md: dependencies point one way)" %
                                    (where, layer, may))
                elif other not in reach.get(module, set()):
                    problems.append("%s: %s is not a declared dependency of %s (add its target to DEPENDS or "
                                    "target_link_libraries in %s/CMakeLists.txt)" %
                                    (where, other, module, os.path.join("src", module)))
    return problems


def self_test():
    """The checker on small trees with known answers, so the real check cannot pass vacuously."""

    scratch = tempfile.TemporaryDirectory(prefix="mh_include_dag_")

    def tree(files):
        d = tempfile.mkdtemp(dir=scratch.name)
        for rel, text in files.items():
            p = os.path.join(d, rel)
            os.makedirs(os.path.dirname(p), exist_ok=True)
            with open(p, "w", encoding="utf-8") as f:
                f.write(text)
        return d

    base = {
        "src/core/CMakeLists.txt": "add_library(mh_core STATIC a.cpp)\n",
        "src/core/a.hpp": "#pragma once\n#include <vector>\n#include <net/if.h>\n",
        "src/net/CMakeLists.txt": "add_library(mh_net STATIC u.cpp)\ntarget_link_libraries(mh_net PUBLIC mh_core)\n",
        "src/net/u.hpp": '#include "core/a.hpp"\n',
        "src/server/CMakeLists.txt": "add_library(mh_server STATIC s.cpp)\n",
        "src/server/s.hpp": "",
        "src/trackers/a/CMakeLists.txt": "# a tracker\nmh_add_tracker(a SOURCES a.cpp\n  DEPENDS mh_net)\n",
        "src/trackers/a/a.hpp": '#include "core/a.hpp"\n#include "net/u.hpp"\n',
        "src/trackers/b/CMakeLists.txt": "add_library(mh_b_common STATIC c.cpp)\nmh_add_tracker(b SOURCES b.cpp)\n",
        "src/trackers/b/b.hpp": "",
    }
    cases = [
        ("clean tree", {}, []),
        ("core includes server", {"src/core/a.hpp": '#include "server/s.hpp"\n'},
         ['src/core/a.hpp:1: core includes "server/s.hpp": core may include no other module']),
        ("angle-bracket project include", {"src/net/u.hpp": "\n#include <server/s.hpp>\n"},
         ['src/net/u.hpp:2: net includes "server/s.hpp": net may include only core']),
        ("tracker includes another tracker", {"src/trackers/a/x.cpp": '#include "trackers/b/b.hpp"\n'},
         ['src/trackers/a/x.cpp:1: trackers/a includes "trackers/b/b.hpp": trackers/b is not a declared dependency']),
        ("relative include escapes the folder", {"src/trackers/a/x.cpp": '#include "../b/b.hpp"\n'},
         ['src/trackers/a/x.cpp:1: trackers/a includes "../b/b.hpp": trackers/b is not a declared dependency']),
        ("declared dependency on another tracker's library",
         {"src/trackers/a/CMakeLists.txt": "mh_add_tracker(a SOURCES a.cpp DEPENDS mh_net mh_b_common)\n",
          "src/trackers/a/x.cpp": '#include "trackers/b/b.hpp"\n'}, []),
        ("net without linking it", {"src/trackers/b/b.hpp": '#include "net/u.hpp"\n'},
         ['src/trackers/b/b.hpp:1: trackers/b includes "net/u.hpp": net is not a declared dependency']),
        ("a plug-in may not include server even if linked",
         {"src/trackers/a/CMakeLists.txt": "mh_add_tracker(a SOURCES a.cpp DEPENDS mh_net mh_server)\n",
          "src/trackers/a/x.cpp": '#include "server/s.hpp"\n'},
         ['src/trackers/a/x.cpp:1: trackers/a includes "server/s.hpp": <plug-in> may include only']),
    ]
    failures = 0
    for name, overrides, expected in cases:
        files = dict(base)
        files.update(overrides)
        got = check(tree(files))
        ok = len(got) == len(expected) and all(g.startswith(e) for g, e in zip(got, expected))
        print("%s: %s" % ("ok  " if ok else "FAIL", name))
        if not ok:
            failures += 1
            print("  expected: %s\n  got:      %s" % (expected, got))
    scratch.cleanup()
    return 1 if failures else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    ap.add_argument("--self-test", action="store_true")
    args = ap.parse_args()
    if args.self_test:
        return self_test()
    root = os.path.abspath(args.root)
    problems = check(root)
    for p in problems:
        print(p)
    if problems:
        print("%d include(s) break the layering (STYLE.md, \"Dependencies point one way\"); "
              "rules in tests/arch/check_includes.py" % len(problems))
        return 1
    print("include DAG ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
