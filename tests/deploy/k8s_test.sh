#!/usr/bin/env bash
# Checks the Kubernetes recipe's manifests (deploy/k8s/*.yaml) without a
# cluster: every file parses as YAML, and the fields docs/deploy.md
# ("Kubernetes") relies on are there and agree with each other and with the
# binaries in BUILD_DIR — kinds, the binaries the containers run, every flag
# against that binary's --help, ports between containers, readiness probes
# (`shrinkrl health`) and Services, the actors' --learner, the learner's
# --model-server, /runs backed by the claim template, the NetworkPolicy's
# selectors, the credentials Secret mounted into every container with the
# TLS and token flags (and probes) naming its files — runs the recipe's
# `shrinkrl credentials --host ...` and checks the certificate's names, and
# runs the learner container's start-up wrapper against a stub learner. It does not apply anything: the recipe stays untested on a
# real cluster. Needs /usr/bin/python3 with yaml (Debian python3-yaml,
# `deploy/install-deps.sh test`); no root, a few seconds.
#
#   tests/deploy/k8s_test.sh BUILD_DIR
#
# One line per check; exits 1 at the first failure, naming it.
set -euo pipefail
[ $# -eq 1 ] || { echo "usage: $0 BUILD_DIR" >&2; exit 2; }
say() { echo "k8s_test: $*"; }
fail() { say "FAIL: $*"; exit 1; }

build=$(cd "$1" && pwd) || fail "no build directory '$1'"
src=$(cd "$(dirname "$0")/../.." && pwd)
bin=$build/deploy
py=/usr/bin/python3
[ -x "$py" ] || fail "$py is missing"
"$py" -c 'import yaml' 2>/dev/null ||
  fail "python3 has no yaml module (apt-get install python3-yaml, or deploy/install-deps.sh test)"

work=$(mktemp -d /tmp/shrinkrl-k8s.XXXXXX)
trap 'rm -rf "$work"' EXIT
for b in shrinkrl-learner shrinkrl-model-server shrinkrl-actor; do
  [ -x "$bin/$b" ] || fail "$bin/$b is not built"
  "$bin/$b" --help > "$work/$b.help" 2>&1 || fail "$bin/$b --help failed"
done
[ -x "$bin/shrinkrl" ] || fail "$bin/shrinkrl is not built"
"$bin/shrinkrl" health --help > "$work/shrinkrl-health.help" 2>&1 ||
  fail "$bin/shrinkrl health --help failed"
say "ok: --help of shrinkrl-learner, shrinkrl-model-server, shrinkrl-actor, shrinkrl health"

"$py" - "$src" "$work" "$bin" <<'PY'
import glob, os, re, subprocess, sys
import yaml

src, work, bin_dir = sys.argv[1], sys.argv[2], sys.argv[3]
k8s = os.path.join(src, "deploy", "k8s")


def ok(msg):
    print("k8s_test: ok: " + msg, flush=True)


def fail(msg):
    print("k8s_test: FAIL: " + msg, flush=True)
    sys.exit(1)


def check(cond, msg, why=""):
    if not cond:
        fail(msg + (": " + why if why else ""))
    ok(msg)


def get(obj, path, where):
    """obj[a][b]... for path 'a.b...'; fails naming the missing field."""
    cur = obj
    for key in path.split("."):
        if isinstance(cur, list):
            if not (key.isdigit() and int(key) < len(cur)):
                fail("%s: no %s" % (where, path))
            cur = cur[int(key)]
        elif isinstance(cur, dict) and key in cur:
            cur = cur[key]
        else:
            fail("%s: no %s" % (where, path))
    return cur


def selects(selector, labels):
    return bool(selector) and all(labels.get(k) == v for k, v in selector.items())


# --- every file parses, every document is a named Kubernetes object -------
files = sorted(glob.glob(os.path.join(k8s, "*.yaml")))
check(files, "deploy/k8s/ has manifests", "no *.yaml in " + k8s)
docs = []
for f in files:
    name = os.path.relpath(f, src)
    try:
        with open(f) as fh:
            loaded = [d for d in yaml.safe_load_all(fh) if d is not None]
    except yaml.YAMLError as e:
        fail("%s parses as YAML: %s" % (name, e))
    for d in loaded:
        if not isinstance(d, dict):
            fail("%s: a document is not a mapping" % name)
        for field in ("apiVersion", "kind", "metadata.name"):
            get(d, field, name)
        d["_file"] = name
        docs.append(d)
    ok("%s parses as YAML (%s)" % (name, ", ".join(
        "%s/%s" % (d["kind"], d["metadata"]["name"]) for d in loaded)))

by_kind = {}
for d in docs:
    by_kind.setdefault(d["kind"], []).append(d)
want = {"StatefulSet": 1, "Deployment": 1, "Service": 2, "NetworkPolicy": 1}
got = {k: len(by_kind.get(k, [])) for k in want}
check(got == want, "kinds: 1 StatefulSet, 1 Deployment, 2 Services, 1 NetworkPolicy",
      "found %s" % got)
api = {"StatefulSet": "apps/v1", "Deployment": "apps/v1", "Service": "v1",
       "NetworkPolicy": "networking.k8s.io/v1"}
for d in docs:
    if d["kind"] in api and d["apiVersion"] != api[d["kind"]]:
        fail("%s %s: apiVersion %s, expected %s" % (
            d["_file"], d["kind"], d["apiVersion"], api[d["kind"]]))
ok("apiVersions: apps/v1, v1, networking.k8s.io/v1")
sts, = by_kind["StatefulSet"]
dep, = by_kind["Deployment"]
services = by_kind["Service"]
netpol, = by_kind["NetworkPolicy"]


# --- workloads: replicas, selectors -----------------------------------------
def pod_labels(w):
    where = "%s/%s" % (w["kind"], w["metadata"]["name"])
    sel = get(w, "spec.selector.matchLabels", where)
    labels = get(w, "spec.template.metadata.labels", where)
    if not selects(sel, labels):
        fail("%s: spec.selector %s does not select its pod labels %s" % (where, sel, labels))
    return labels


learner_labels = pod_labels(sts)
actor_labels = pod_labels(dep)
check(get(sts, "spec.replicas", "StatefulSet") == 1, "StatefulSet replicas is 1 (one learner)")
check(not selects(get(sts, "spec.selector.matchLabels", "StatefulSet"), actor_labels)
      and not selects(get(dep, "spec.selector.matchLabels", "Deployment"), learner_labels),
      "the StatefulSet's and the Deployment's selectors do not overlap")


# --- help output: the flags each binary accepts -------------------------------
def accepted(help_name):
    with open(os.path.join(work, help_name + ".help")) as fh:
        text = fh.read()
    flags = set(re.findall(r"^\s+(?:-\w,)?(--[A-Za-z0-9][\w-]*)", text, re.M))
    if not flags:
        fail("no flags found in %s --help" % help_name)
    return flags


binaries = ("shrinkrl-learner", "shrinkrl-model-server", "shrinkrl-actor")
accepts = {b: accepted(b) for b in binaries}
accepts["shrinkrl health"] = accepted("shrinkrl-health")


def parse_flags(words, binary, where):
    """{flag: value or True}; every word must be --flag or --flag=value."""
    flags = {}
    for w in words:
        if not isinstance(w, str) or not w.startswith("--"):
            fail("%s: argument %r is not --flag[=value]" % (where, w))
        name, eq, value = w.partition("=")
        if name not in accepts[binary]:
            fail("%s: %s does not accept %s (its --help lists %s)" % (
                where, binary, name, " ".join(sorted(accepts[binary]))))
        if name in flags:
            fail("%s: %s given twice" % (where, name))
        flags[name] = value if eq else True
    return flags


containers = {}  # binary -> (container, flags)
image = None
for w in (sts, dep):
    for c in get(w, "spec.template.spec.containers", w["kind"]):
        where = "%s %s container %s" % (w["_file"], w["kind"], c.get("name"))
        cmd = list(c.get("command") or []) + list(c.get("args") or [])
        if not cmd:
            fail(where + ": no command")
        if cmd[0] in ("/bin/sh", "sh") and len(cmd) >= 4 and cmd[1] == "-c":
            # The learner's start-up wrapper: sh -c SCRIPT BINARY FLAGS...
            script, binary, words = cmd[2], cmd[3], cmd[4:]
            if binary not in binaries:
                fail("%s: wrapper's $0 %r is not one of %s" % (where, binary, binaries))
            if ('exec %s "$@"' % binary) not in script:
                fail('%s: the wrapper does not `exec %s "$@"`' % (where, binary))
            if "$(" in script:
                fail(where + ": the wrapper contains '$(', which Kubernetes expands as $(VAR)")
            for extra in re.findall(r"set -- \"\$@\" (--[\w-]+)", script):
                if extra not in accepts[binary]:
                    fail("%s: the wrapper adds %s, which %s does not accept" % (where, extra, binary))
            c["_script"] = script
        else:
            binary, words = cmd[0], cmd[1:]
        if binary not in binaries:
            fail("%s: runs %r, not one of %s" % (where, binary, ", ".join(binaries)))
        if binary in containers:
            fail("%s: a second container runs %s" % (where, binary))
        flags = parse_flags(words, binary, where)
        containers[binary] = (c, flags, w)
        ok("%s runs %s with flags it accepts: %s" % (
            where, binary, " ".join(sorted(flags))))
        if image is None:
            image = c.get("image")
        if not c.get("image") or c.get("image") != image:
            fail("%s: image %r, the others use %r" % (where, c.get("image"), image))
        req = get(c, "resources.requests", where)
        if "cpu" not in req or "memory" not in req:
            fail(where + ": resources.requests needs cpu and memory")
check(set(containers) == set(binaries), "containers run all three binaries",
      "found %s" % sorted(containers))
check(all(containers[b][2] is sts for b in ("shrinkrl-learner", "shrinkrl-model-server"))
      and containers["shrinkrl-actor"][2] is dep,
      "learner and model server in the StatefulSet's pod, actors in the Deployment")
ok("every container uses image %s and has cpu/memory requests" % image)

learner_c, learner_f, _ = containers["shrinkrl-learner"]
ms_c, ms_f, _ = containers["shrinkrl-model-server"]
actor_c, actor_f, _ = containers["shrinkrl-actor"]

for flag in ("--env", "--seed"):
    values = {b: containers[b][1].get(flag) for b in binaries}
    check(len(set(values.values())) == 1 and None not in values.values(),
          "the same %s=%s in all three containers" % (flag, values["shrinkrl-learner"]),
          "got %s" % values)
check(learner_f.get("--algo") == "ppo-mbs", "the learner runs --algo=ppo-mbs (it uses the model server)",
      "got %r" % learner_f.get("--algo"))


# --- ports: --listen, containerPort, probes, Services -------------------------
def one_port(c, where):
    ports = c.get("ports") or []
    if len(ports) != 1 or "containerPort" not in ports[0]:
        fail(where + ": expected exactly one containerPort")
    return int(ports[0]["containerPort"])


ports = {}
for binary, default in (("shrinkrl-learner", 50051), ("shrinkrl-model-server", 50052)):
    c, flags, _ = containers[binary]
    port = one_port(c, binary)
    listen = flags.get("--listen")
    check(listen == "0.0.0.0:%d" % port,
          "%s --listen=%s binds all pod addresses on its containerPort %d" % (binary, listen, port),
          "expected --listen=0.0.0.0:%d" % port)
    check(port == default, "%s serves on the documented port %d" % (binary, default), "got %d" % port)
    probe = get(c, "readinessProbe.exec.command", binary)
    check(probe[:2] == ["shrinkrl", "health"],
          "%s readiness probe execs `shrinkrl health`" % binary, "got %s" % probe)
    hflags = parse_flags([w for w in probe[2:] if w.startswith("--")], "shrinkrl health",
                         binary + " readinessProbe")
    addrs = [w for w in probe[2:] if not w.startswith("--")]
    check(addrs == ["127.0.0.1:%d" % port],
          "%s readiness probe checks 127.0.0.1:%d" % (binary, port), "got %s" % addrs)
    timeout = float(hflags.get("--timeout", 5))
    check(get(c, "readinessProbe", binary).get("timeoutSeconds", 1) > timeout,
          "%s probe timeoutSeconds exceeds `shrinkrl health --timeout` (%g s)" % (binary, timeout))
    ports[binary] = port

check(learner_f.get("--model-server") == "127.0.0.1:%d" % ports["shrinkrl-model-server"],
      "the learner's --model-server is the pod's loopback 127.0.0.1:%d" % ports["shrinkrl-model-server"],
      "got %r" % learner_f.get("--model-server"))

svc_for = {}
for s in services:
    where = "%s Service/%s" % (s["_file"], s["metadata"]["name"])
    check(s["spec"].get("type", "ClusterIP") == "ClusterIP", where + " is ClusterIP (cluster-internal)")
    sel = get(s, "spec.selector", where)
    check(selects(sel, learner_labels) and not selects(sel, actor_labels),
          where + " selects the learner StatefulSet's pod")
    sports = get(s, "spec.ports", where)
    if len(sports) != 1:
        fail(where + ": expected one port")
    p = sports[0]
    target = p.get("targetPort", p.get("port"))
    binary = [b for b, n in ports.items() if target == n or
              target == (containers[b][0]["ports"][0].get("name"))]
    check(len(binary) == 1 and p.get("port") == ports[binary[0]],
          "%s port %s -> targetPort %s is %s's containerPort" % (
              where, p.get("port"), target, binary[0] if binary else "?"),
          "no container serves it, or port differs from the container's")
    svc_for[binary[0]] = (s["metadata"]["name"], p["port"])
check(set(svc_for) == {"shrinkrl-learner", "shrinkrl-model-server"},
      "one Service per server port", "got %s" % svc_for)
check(sts["spec"].get("serviceName") in [s["metadata"]["name"] for s in services],
      "StatefulSet serviceName %r is one of the Services" % sts["spec"].get("serviceName"))

learner_svc = "%s:%d" % svc_for["shrinkrl-learner"]
check(actor_f.get("--learner") == learner_svc,
      "the actors' --learner is the learner Service %s" % learner_svc,
      "got %r" % actor_f.get("--learner"))
check("--actor-id" not in actor_f, "actors take no --actor-id (the learner assigns ids)")
check(int(dep["spec"].get("replicas", 1)) == int(learner_f.get("--actors", 1)),
      "Deployment replicas %s equals the learner's --actors %s" % (
          dep["spec"].get("replicas", 1), learner_f.get("--actors", 1)))
check(actor_c.get("ports") in (None, []) and "readinessProbe" not in actor_c,
      "actors listen on nothing (no ports, no probe)")

# --- /runs backed by the claim template ---------------------------------------
claims = {get(t, "metadata.name", "volumeClaimTemplates"): t
          for t in (sts["spec"].get("volumeClaimTemplates") or [])}
check(len(claims) == 1, "the StatefulSet has one volumeClaimTemplate", "got %s" % list(claims))
claim_name, claim = next(iter(claims.items()))
get(claim, "spec.resources.requests.storage", "volumeClaimTemplate " + claim_name)
check("ReadWriteOnce" in (claim["spec"].get("accessModes") or []),
      "claim template %s: ReadWriteOnce with a storage request (%s)" % (
          claim_name, claim["spec"]["resources"]["requests"]["storage"]))
pod_volumes = [v.get("name") for v in (sts["spec"]["template"]["spec"].get("volumes") or [])]
check(claim_name not in pod_volumes, "no pod volume shadows the claim template %s" % claim_name)
for binary in ("shrinkrl-learner", "shrinkrl-model-server"):
    mounts = {m.get("mountPath"): m.get("name") for m in (containers[binary][0].get("volumeMounts") or [])}
    check(mounts.get("/runs") == claim_name,
          "%s mounts /runs from the claim template %s" % (binary, claim_name), "got %s" % mounts)
check(learner_f.get("--out") == "/runs" and learner_f.get("--name") not in (None, True),
      "the learner writes /runs/%s (--out=/runs --name)" % learner_f.get("--name"))
state = ms_f.get("--state-dir")
check(isinstance(state, str) and state.startswith("/runs/"),
      "the model server's --state-dir %s is on the claim" % state)
check(get(sts, "spec.template.spec.securityContext.fsGroup", "StatefulSet") is not None,
      "the pod sets fsGroup (the image's shrinkrl user can write the claim)")

# --- credentials: mutual TLS and the token, from one Secret -------------------
# The flags that name a credential file, and the file `shrinkrl credentials`
# writes for each (the Secret's keys, made with kubectl --from-file).
cred_file = {"--tls-cert": "cert.pem", "--tls-key": "key.pem", "--tls-ca": "ca.pem",
             "--tls-client-ca": "ca.pem", "--auth-token-file": "token"}
server_side = ("--tls-cert", "--tls-key", "--tls-client-ca", "--auth-token-file")
client_side = ("--tls-cert", "--tls-key", "--tls-ca", "--auth-token-file")


def secret_mount(binary):
    c, _, w = containers[binary]
    volumes = {v.get("name"): v for v in (w["spec"]["template"]["spec"].get("volumes") or [])}
    found = [(volumes[m.get("name")]["secret"], m) for m in (c.get("volumeMounts") or [])
             if "secret" in volumes.get(m.get("name"), {})]
    if len(found) != 1:
        fail("%s: expected one mounted Secret volume, found %d" % (binary, len(found)))
    return found[0]


secrets = set()
for binary, want in (("shrinkrl-model-server", server_side),
                     ("shrinkrl-learner", server_side + ("--tls-ca",)),
                     ("shrinkrl-actor", client_side)):
    c, flags, w = containers[binary]
    secret, mount = secret_mount(binary)
    secrets.add(secret.get("secretName"))
    mode = secret.get("defaultMode", 0o644)
    check(mount.get("readOnly") is True and mode & 0o007 == 0,
          "%s mounts Secret %s read-only at %s, mode %o (nothing for others)" % (
              binary, secret.get("secretName"), mount.get("mountPath"), mode))
    check(get(w, "spec.template.spec.securityContext.fsGroup", binary) is not None,
          "%s's pod sets fsGroup (the Secret's files are group-readable)" % binary)
    for flag in want:
        path = "%s/%s" % (mount.get("mountPath"), cred_file[flag])
        check(flags.get(flag) == path, "%s %s=%s" % (binary, flag, path),
              "got %r" % flags.get(flag))
    if binary != "shrinkrl-actor":
        check("--refuse-insecure" in flags,
              "%s --refuse-insecure (never plaintext on 0.0.0.0)" % binary)
        probe = get(c, "readinessProbe.exec.command", binary)
        pflags = parse_flags([x for x in probe[2:] if x.startswith("--")], "shrinkrl health",
                             binary + " readinessProbe")
        for flag in ("--tls-ca", "--tls-cert", "--tls-key"):
            path = "%s/%s" % (mount.get("mountPath"), cred_file[flag])
            check(pflags.get(flag) == path, "%s probe %s=%s (mutual TLS)" % (binary, flag, path),
                  "got %r" % pflags.get(flag))
check(len(secrets) == 1 and None not in secrets,
      "all three containers use the one Secret %s" % sorted(map(str, secrets)))
secret_name = secrets.pop()

# The recipe's own commands make that Secret: `shrinkrl credentials` with the
# learner Service's name (the host the actors dial), then kubectl.
with open(os.path.join(src, "docs", "deploy.md")) as fh:
    recipe = fh.read().split("## Kubernetes", 1)[-1].split("\n## ", 1)[0]
made = re.search(r"shrinkrl credentials((?: --host [\w.-]+)+) (\S+)", recipe)
check(made is not None, "docs/deploy.md's Kubernetes section runs `shrinkrl credentials --host ...`")
hosts, cred_dir = made.group(1).split()[1::2], made.group(2)
learner_host = actor_f["--learner"].rsplit(":", 1)[0]
check(learner_host in hosts, "its --host names include the actors' learner host %s" % learner_host,
      "got %s" % hosts)
check(("kubectl create secret generic %s --from-file=%s" % (secret_name, cred_dir)) in recipe,
      "it creates Secret %s from that folder with kubectl" % secret_name)
out = os.path.join(work, "credentials")
r = subprocess.run([os.path.join(bin_dir, "shrinkrl"), "credentials"] +
                   [w for h in hosts for w in ("--host", h)] + [out],
                   capture_output=True, text=True, timeout=30)
check(r.returncode == 0, "`shrinkrl credentials --host %s` runs" % " --host ".join(hosts),
      r.stdout + r.stderr)
check(sorted(os.listdir(out)) == sorted(set(cred_file.values())),
      "it writes exactly the files the flags name: %s" % ", ".join(sorted(set(cred_file.values()))),
      "got %s" % sorted(os.listdir(out)))
r = subprocess.run(["openssl", "x509", "-in", os.path.join(out, "cert.pem"), "-noout",
                    "-ext", "subjectAltName"], capture_output=True, text=True, timeout=30)
sans = r.stdout
check(r.returncode == 0 and all(("DNS:" + h) in sans for h in hosts)
      and "IP Address:127.0.0.1" in sans,
      "its certificate holds %s and 127.0.0.1 (the probes and the learner's --model-server)" %
      ", ".join("DNS:" + h for h in hosts), sans.strip() or r.stderr)

# --- NetworkPolicy -------------------------------------------------------------
where = "NetworkPolicy/" + netpol["metadata"]["name"]
check(selects(get(netpol, "spec.podSelector.matchLabels", where), learner_labels),
      where + " applies to the learner's pod")
check("Ingress" in (netpol["spec"].get("policyTypes") or []), where + " restricts Ingress")
rules = netpol["spec"].get("ingress") or []
allowed = set()
for r in rules:
    srcs = r.get("from") or []
    if not srcs or not all("podSelector" in f and selects(f["podSelector"].get("matchLabels"), actor_labels)
                           and len(f) == 1 for f in srcs):
        fail(where + ": an ingress rule admits more than the actor pods: %s" % srcs)
    for p in r.get("ports") or [{}]:
        allowed.add(p.get("port"))
check(allowed == {ports["shrinkrl-learner"]},
      "%s admits only the actor pods, only to port %d" % (where, ports["shrinkrl-learner"]),
      "ports admitted: %s" % sorted(map(str, allowed)))

# --- the learner's start-up wrapper, against a stub learner --------------------
script = learner_c.get("_script")
check(script is not None, "the learner container starts through its wrapper")
stub = os.path.join(work, "stub")
os.makedirs(stub)
with open(os.path.join(stub, "shrinkrl-learner"), "w") as fh:
    fh.write('#!/bin/sh\nprintf "%s\\n" "$@" > "$STUB_ARGS"\n')
os.chmod(os.path.join(stub, "shrinkrl-learner"), 0o755)
runs = os.path.join(work, "runs")
run_dir = os.path.join(runs, learner_f["--name"])
words = [w if not w.startswith("--out=") else "--out=" + runs
         for w in (learner_c.get("args") or [])]


def wrapper(case):
    os.makedirs(runs, exist_ok=True)
    args_file = os.path.join(work, "args-" + case)
    env = dict(os.environ, PATH=stub + ":" + os.environ["PATH"], STUB_ARGS=args_file)
    r = subprocess.run(["/bin/sh", "-c", script, "shrinkrl-learner"] + words,
                       env=env, cwd=work, capture_output=True, text=True, timeout=10)
    if r.returncode != 0 or not os.path.exists(args_file):
        fail("wrapper (%s) failed: rc %d: %s%s" % (case, r.returncode, r.stdout, r.stderr))
    with open(args_file) as fh:
        return fh.read().split("\n")[:-1]


got = wrapper("fresh")
check(got == words, "wrapper, no run directory: execs the learner with its flags unchanged",
      "got %s" % got)
os.makedirs(run_dir)
open(os.path.join(run_dir, "config.json"), "w").close()
got = wrapper("no-checkpoint")
moved = [d for d in os.listdir(runs) if d.startswith(learner_f["--name"] + ".no-checkpoint-")]
check(got == words and not os.path.exists(run_dir) and len(moved) == 1,
      "wrapper, run directory without a checkpoint: moves it aside (%s), starts afresh" %
      (moved[0] if moved else "?"), "args %s, left %s" % (got, os.listdir(runs)))
os.makedirs(os.path.join(run_dir, "checkpoints"))
open(os.path.join(run_dir, "config.json"), "w").close()
open(os.path.join(run_dir, "checkpoints", "ckpt-000003.ckpt"), "w").close()
got = wrapper("checkpoint")
check(got == words + ["--resume"], "wrapper, run directory with a checkpoint: adds --resume",
      "got %s" % got)

# --- the recipe is documented, and said to be untested ------------------------
with open(os.path.join(src, "docs", "deploy.md")) as fh:
    doc = fh.read()
section = doc.split("## Kubernetes", 1)[1].split("\n## ", 1)[0] if "## Kubernetes" in doc else ""
check(section and "deploy/k8s/" in section and "untested" in section.lower(),
      'docs/deploy.md has a "Kubernetes" section naming deploy/k8s/ and saying it is untested')
print("k8s_test: PASS (%d manifests, %d objects)" % (len(files), len(docs)), flush=True)
PY
