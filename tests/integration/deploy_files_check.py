#!/usr/bin/env python3
"""Checks that the shipped deployment files are secure by default (docs/SECURITY.md, "Deployment").

Usage: deploy_files_check.py REPO_ROOT [BUILD_DIR]

Parses every YAML under deploy/k8s, deploy/docker-compose.yml, the HAProxy configurations and the
Dockerfile, and checks: pinned images; the hardening of every pod, container and compose service;
TLS, mTLS and bearer tokens on every lidarcast-server; resources consistent with the documented
memory; NetworkPolicies that open the gRPC port to clients and the proxy only and /metrics to
Prometheus only; Grafana without default credentials; no key material in the repository. Then
runs deploy/make-dev-secrets.sh into a temporary directory and checks its output with openssl (and
with `haproxy -c` when HAProxy is installed), and deletes it. With BUILD_DIR, also checks that
lidarcast-server knows every flag the files pass it, runs it (--baselines_only, on loopback)
with those files as the image's default command does, and HAProxy with
deploy/haproxy/haproxy.cfg in front of it: a client with a certificate and the token is served
directly and through the proxy, one without the token, without a certificate or in plaintext is
refused, and the image's HEALTHCHECK command passes. Prints one FAIL line per failed check and
exits 1 if any failed; needs python3-yaml and openssl.
"""
import math
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import time

import yaml

# docs/PERFORMANCE.md, "Server memory": the shipped 64x512 model's server under overload.
LOADED_SERVER_BYTES = 1.2e9
DEFAULT_UNWRITTEN_MB = 256  # --max_unwritten_mb's default
TLS_FLAGS = ("tls_cert", "tls_key", "tls_client_ca", "auth_tokens")
WORKLOAD_KINDS = ("Deployment", "StatefulSet", "DaemonSet", "ReplicaSet", "Job")
SECRET_FILES = ("ca.crt", "ca.key", "server.crt", "server.key", "proxy.pem", "client.crt",
                "client.key", "tokens", "client.token", "grafana-admin-password")


class Checks:
    def __init__(self):
        self.passed = 0
        self.failed = []
        self.notes = []
        self.server_flags = {}  # flag name -> where the deployment files pass it to the server

    def check(self, ok, where, message):
        if ok:
            self.passed += 1
        else:
            self.failed.append(f"{where}: {message}")
        return bool(ok)

    def fail(self, where, message):
        return self.check(False, where, message)


# ---------------------------------------------------------------------------------------------
# Small parsers.


def parse_flags(args):
    """{name: value} of `--name=value` and `--name value` arguments; bare `--name` is "true"."""
    flags = {}
    args = [str(a) for a in (args or [])]
    i = 0
    while i < len(args):
        a = args[i]
        if a.startswith("--"):
            if "=" in a:
                name, value = a[2:].split("=", 1)
            elif i + 1 < len(args) and not args[i + 1].startswith("--"):
                name, value = a[2:], args[i + 1]
                i += 1
            else:
                name, value = a[2:], "true"
            flags[name] = value
        i += 1
    return flags


def k8s_bytes(q):
    m = re.fullmatch(r"([0-9.]+)([EPTGMK]i?|[mk])?", str(q).strip())
    if not m:
        return None
    units = {None: 1, "k": 1e3, "K": 1e3, "M": 1e6, "G": 1e9, "T": 1e12, "P": 1e15, "E": 1e18,
             "Ki": 2**10, "Mi": 2**20, "Gi": 2**30, "Ti": 2**40, "Pi": 2**50, "Ei": 2**60,
             "m": 1e-3}
    return float(m.group(1)) * units[m.group(2)]


def k8s_cpu(q):
    s = str(q).strip()
    return float(s[:-1]) / 1000 if s.endswith("m") else float(s)


def compose_bytes(q):
    m = re.fullmatch(r"([0-9.]+)\s*([bkmg])?b?", str(q).strip().lower())
    if not m:
        return None
    return float(m.group(1)) * {None: 1, "b": 1, "k": 2**10, "m": 2**20, "g": 2**30}[m.group(2)]


def image_parts(image):
    """(repository base name, tag or None, digest or None)."""
    image = str(image)
    digest = None
    if "@" in image:
        image, digest = image.split("@", 1)
    last = image.rsplit("/", 1)[-1]
    tag = last.split(":", 1)[1] if ":" in last else None
    return last.split(":", 1)[0], tag, digest


def check_image(c, where, image, version):
    name, tag, digest = image_parts(image)
    if digest:
        c.check(digest.startswith("sha256:"), where, f"image {image}: a digest is sha256:...")
        return name
    if not c.check(tag is not None, where, f"image {image} has no tag (means :latest)"):
        return name
    c.check(tag != "latest", where, f"image {image}: no :latest")
    if name == "lidarcast":
        c.check(tag == version or tag.startswith(version + "-"), where,
                f"image {image}: lidarcast images carry the project's version {version}")
    else:
        c.check(re.match(r"v?\d+\.\d+\.\d+", tag), where,
                f"image {image}: pin a specific version (major.minor.patch), not '{tag}'")
    return name


def selector_matches(selector, labels):
    if selector is None:
        return False
    for k, v in (selector.get("matchLabels") or {}).items():
        if labels.get(k) != v:
            return False
    for e in selector.get("matchExpressions") or []:
        key, op, values = e.get("key"), e.get("operator"), e.get("values") or []
        if op == "In" and labels.get(key) not in values:
            return False
        if op == "NotIn" and labels.get(key) in values:
            return False
        if op == "Exists" and key not in labels:
            return False
        if op == "DoesNotExist" and key in labels:
            return False
    return True


def haproxy_preprocess(text, defined):
    """The lines HAProxy keeps of a configuration, given the environment variables set."""
    out, stack = [], []  # stack of (this branch taken, some branch already taken)
    for raw in text.splitlines():
        line = raw.strip()
        cond = re.fullmatch(r"\.(if|elif)\s+(!?)defined\((\w+)\)", line)
        if cond:
            value = (cond.group(3) in defined) != (cond.group(2) == "!")
            if cond.group(1) == "if":
                stack.append((value, value))
            elif not stack:
                raise ValueError(f"'{line}' without .if")
            else:
                taken = stack[-1][1]
                stack[-1] = (value and not taken, taken or value)
            continue
        if line.startswith(".if") or line.startswith(".elif"):
            raise ValueError(f"cannot evaluate '{line}'")
        if line in (".else", ".endif") and not stack:
            raise ValueError(f"'{line}' without .if")
        if line == ".else":
            stack[-1] = (not stack[-1][1], True)
            continue
        if line == ".endif":
            stack.pop()
            continue
        if all(s[0] for s in stack) and not line.startswith("."):
            out.append(raw)
    return out


def haproxy_tls_problems(lines):
    """What is wrong with a configuration's TLS: every bind terminates TLS and requires client
    certificates; every server connects with TLS and verifies the replica against a CA."""
    problems = []
    sections = []  # (kind, name, [option lines])
    for raw in lines:
        line = raw.split("#", 1)[0].rstrip()
        if not line.strip():
            continue
        if not raw[0].isspace():
            words = line.split()
            sections.append((words[0], words[1] if len(words) > 1 else "", []))
        elif sections:
            sections[-1][2].append(line.strip())
    defaults = []
    binds = servers = 0
    for kind, name, opts in sections:
        if kind == "defaults":
            defaults = [o for o in opts if o.startswith("default-server ")]
        if kind not in ("frontend", "backend", "listen"):
            continue
        default_server = " ".join(defaults + [o for o in opts if o.startswith("default-server ")])
        for o in opts:
            words = o.split()
            if words[0] == "bind":
                binds += 1
                if "ssl" not in words or "crt" not in words:
                    problems.append(f"{kind} {name}: '{o}' does not terminate TLS (ssl crt ...)")
                if "verify required" not in o:
                    problems.append(f"{kind} {name}: '{o}' does not require client certificates")
            if words[0] in ("server", "server-template"):
                servers += 1
                effective = default_server + " " + o
                if "ssl" not in effective.split():
                    problems.append(f"{kind} {name}: '{o}' connects without TLS")
                if "verify required" not in effective or "ca-file" not in effective:
                    problems.append(f"{kind} {name}: '{o}' does not verify the replica "
                                    "(verify required ca-file ...)")
                if "verify none" in effective:
                    problems.append(f"{kind} {name}: '{o}' has verify none")
    if binds == 0:
        problems.append("no bind line")
    if servers == 0:
        problems.append("no server line")
    return problems


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, **kw)


# ---------------------------------------------------------------------------------------------
# Kubernetes.


def pod_specs(doc):
    kind, spec = doc.get("kind"), doc.get("spec") or {}
    if kind in WORKLOAD_KINDS:
        t = spec.get("template") or {}
        return [((t.get("metadata") or {}).get("labels") or {}, t.get("spec") or {})]
    if kind == "CronJob":
        t = ((spec.get("jobTemplate") or {}).get("spec") or {}).get("template") or {}
        return [((t.get("metadata") or {}).get("labels") or {}, t.get("spec") or {})]
    if kind == "Pod":
        return [((doc.get("metadata") or {}).get("labels") or {}, spec)]
    return []


def check_k8s(c, root, version):
    kdir = os.path.join(root, "deploy", "k8s")
    docs = []  # (relative path, doc)
    for dirpath, _, names in os.walk(kdir):
        for n in sorted(names):
            if n.endswith((".yaml", ".yml")):
                path = os.path.join(dirpath, n)
                rel = os.path.relpath(path, root)
                try:
                    with open(path) as f:
                        docs += [(rel, d) for d in yaml.safe_load_all(f) if d]
                except yaml.YAMLError as e:
                    c.fail(rel, f"not valid YAML: {e}")
    c.check(docs, "deploy/k8s", "no manifests found")

    servers, proxies = [], []  # dicts describing the lidarcast and haproxy pods
    config_maps = {(d.get("metadata") or {}).get("name"): (rel, d)
                   for rel, d in docs if d.get("kind") == "ConfigMap"}
    secrets = {}
    for rel, d in docs:
        kind = d.get("kind")
        name = (d.get("metadata") or {}).get("name")
        where = f"{rel} {kind}/{name}"
        if kind == "Secret":
            secrets[name] = rel
            c.check(os.sep + "examples" + os.sep in rel or "/examples/" in rel, where,
                    "Secret manifests belong in deploy/k8s/examples/, where `kubectl apply -f "
                    "deploy/k8s/` cannot overwrite real Secrets with them")
            values = dict(d.get("stringData") or {})
            values.update(d.get("data") or {})
            for key, value in values.items():
                c.check("-----BEGIN" not in str(value), where,
                        f"{key} holds PEM data: example Secrets hold placeholders only")
            for line in str(values.get("tokens", "")).splitlines():
                fields = line.split()
                if len(fields) == 3 and not line.lstrip().startswith("#"):
                    c.check(len(fields[1]) < 16, where,
                            f"example token '{fields[1]}' is one the server would accept: use a "
                            "placeholder under 16 characters, which it refuses")
        for labels, spec in pod_specs(d):
            pod = check_pod(c, where, d, labels, spec, version, config_maps)
            if pod and pod["role"] == "server":
                servers.append(pod)
            elif pod and pod["role"] == "proxy":
                proxies.append(pod)

    c.check(servers, "deploy/k8s", "no lidarcast-server workload found")
    c.check(proxies, "deploy/k8s", "no HAProxy workload found")
    for pod in servers + proxies:
        for s in pod["secrets"]:
            c.check(s in secrets, pod["where"],
                    f"Secret {s} has no example manifest under deploy/k8s/examples/")

    policies = [(rel, d) for rel, d in docs if d.get("kind") == "NetworkPolicy"]
    proxy_labels = [p["labels"] for p in proxies]
    for pod in servers:
        check_pod_policies(c, pod, policies, {
            pod["grpc_port"]: lambda peer: peer_is_client(peer, proxy_labels),
            pod["metrics_port"]: peer_is_prometheus,
        })
    for pod in proxies:
        check_pod_policies(c, pod, policies, {
            port: lambda peer: peer_is_client(peer, []) for port in pod["ports"].values()})

    pdbs = [d for _, d in docs if d.get("kind") == "PodDisruptionBudget"]
    for pod in servers:
        d = pod["doc"]
        if d.get("kind") != "Deployment":
            continue
        spec = d.get("spec") or {}
        c.check(int(spec.get("replicas", 1)) >= 2, pod["where"],
                "at least 2 replicas: rotation is a rolling restart")
        unavailable = ((spec.get("strategy") or {}).get("rollingUpdate") or {}).get(
            "maxUnavailable")
        c.check(str(unavailable) in ("0", "0%"), pod["where"],
                "strategy.rollingUpdate.maxUnavailable 0: a rolling restart keeps capacity")
        c.check(any(selector_matches((p.get("spec") or {}).get("selector"), pod["labels"])
                    for p in pdbs), pod["where"], "no PodDisruptionBudget selects these pods")

    for rel, d in docs:
        if d.get("kind") != "Service":
            continue
        spec = d.get("spec") or {}
        if spec.get("type") in ("NodePort", "LoadBalancer"):
            for p in spec.get("ports") or []:
                c.check(p.get("port") != 9464 and p.get("targetPort") not in (9464, "metrics"),
                        f"{rel} Service/{d['metadata'].get('name')}",
                        "the metrics port is not exposed outside the cluster")
    return servers, proxies


def check_pod(c, where, doc, labels, spec, version, config_maps):
    c.check(spec.get("automountServiceAccountToken") is False, where,
            "automountServiceAccountToken: false")
    for host in ("hostNetwork", "hostPID", "hostIPC"):
        c.check(not spec.get(host), where, f"no {host}")
    psc = spec.get("securityContext") or {}
    c.check(psc.get("runAsNonRoot") is True, where, "pod securityContext.runAsNonRoot: true")
    for k in ("runAsUser", "runAsGroup"):
        c.check(isinstance(psc.get(k), int) and psc[k] > 0, where,
                f"pod securityContext.{k}: a fixed non-root id")
    c.check((psc.get("seccompProfile") or {}).get("type") == "RuntimeDefault", where,
            "pod securityContext.seccompProfile.type: RuntimeDefault")
    volumes = {v.get("name"): v for v in spec.get("volumes") or []}
    result = None
    for ct in (spec.get("initContainers") or []) + (spec.get("containers") or []):
        cw = f"{where} container {ct.get('name')}"
        image = check_image(c, cw, ct.get("image", ""), version)
        sc = ct.get("securityContext") or {}
        c.check(sc.get("runAsNonRoot", psc.get("runAsNonRoot")) is True, cw, "runAsNonRoot: true")
        for k in ("runAsUser", "runAsGroup"):
            c.check(isinstance(sc.get(k), int) and sc[k] > 0, cw,
                    f"securityContext.{k}: a fixed non-root id")
        c.check(sc.get("readOnlyRootFilesystem") is True, cw, "readOnlyRootFilesystem: true")
        c.check(sc.get("allowPrivilegeEscalation") is False, cw, "allowPrivilegeEscalation: false")
        c.check(not sc.get("privileged"), cw, "not privileged")
        caps = sc.get("capabilities") or {}
        c.check("ALL" in (caps.get("drop") or []), cw, "capabilities.drop: [ALL]")
        c.check(not caps.get("add"), cw, "no capabilities added")
        c.check((sc.get("seccompProfile") or psc.get("seccompProfile") or {}).get("type")
                == "RuntimeDefault", cw, "seccompProfile RuntimeDefault")
        res = ct.get("resources") or {}
        for part in ("requests", "limits"):
            for r in ("cpu", "memory"):
                c.check(r in (res.get(part) or {}), cw, f"resources.{part}.{r}")
        mounts = {m.get("mountPath"): m for m in ct.get("volumeMounts") or []}
        tmp = mounts.get("/tmp")
        c.check(tmp and "emptyDir" in volumes.get(tmp.get("name"), {}), cw,
                "a writable /tmp from an emptyDir (the root filesystem is read-only)")
        secret_names = set()
        for m in mounts.values():
            v = volumes.get(m.get("name"), {})
            if "secret" in v:
                secret_names.add(v["secret"].get("secretName"))
                c.check(m.get("readOnly") is True, cw, f"Secret mount {m.get('mountPath')} "
                        "is readOnly")
        ports = {p.get("name"): p.get("containerPort") for p in ct.get("ports") or []}
        if image == "lidarcast":
            result = check_k8s_server(c, cw, ct, mounts, volumes, res)
            result.update(role="server", where=cw, doc=doc, labels=labels, ports=ports,
                          secrets=secret_names)
        elif image == "haproxy":
            config = check_k8s_proxy(c, cw, mounts, volumes, config_maps)
            result = dict(role="proxy", where=cw, doc=doc, labels=labels, ports=ports,
                          secrets=secret_names, mounts=mounts, volumes=volumes, config=config)
    return result


def secret_mount_of(path, mounts, volumes):
    for mp, m in mounts.items():
        if path.startswith(mp.rstrip("/") + "/"):
            v = volumes.get(m.get("name"), {})
            if "secret" in v:
                return v["secret"].get("secretName")
            if "projected" in v and all("secret" in s for s in v["projected"].get("sources", [])):
                return "projected"
    return None


def check_k8s_server(c, cw, ct, mounts, volumes, res):
    flags = parse_flags((ct.get("command") or [])[1:] + (ct.get("args") or []))
    c.server_flags.update({f: cw for f in flags})
    for f in TLS_FLAGS:
        if c.check(flags.get(f), cw, f"--{f} is set (TLS, mTLS and tokens on by default)"):
            c.check(secret_mount_of(flags[f], mounts, volumes), cw,
                    f"--{f} {flags[f]} lies in a mounted Secret")
    grpc_port = int(str(flags.get("address", "0.0.0.0:50051")).rsplit(":", 1)[1])
    metrics_port = int(flags.get("metrics_port", 9464))
    c.check(metrics_port not in (0, grpc_port), cw,
            "/metrics on its own port (--metrics_port), apart from gRPC")
    limit = k8s_bytes((res.get("limits") or {}).get("memory", 0)) or 0
    need = LOADED_SERVER_BYTES + int(flags.get("max_unwritten_mb", DEFAULT_UNWRITTEN_MB)) * 2**20
    c.check(limit >= need, cw, f"memory limit {limit / 2**20:.0f} MiB covers the documented "
            f"{LOADED_SERVER_BYTES / 1e9} GB under load plus --max_unwritten_mb "
            f"({need / 2**20:.0f} MiB)")
    cpu = (res.get("limits") or {}).get("cpu")
    threads = int(flags.get("threads", 0))
    c.check(cpu is not None and 1 <= threads <= math.ceil(k8s_cpu(cpu)), cw,
            f"--threads ({threads}) set, at most the CPU limit ({cpu}); 0 means every core "
            "of the node")
    for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
        p = ct.get(probe)
        if not p:
            continue
        c.check("grpc" not in p, cw, f"{probe}: Kubernetes' grpc probe cannot speak TLS")
        cmd = (p.get("exec") or {}).get("command") or []
        if cmd and "lidarcast-client" in str(cmd[0]):
            pf = parse_flags(cmd[1:])
            c.check(pf.get("tls_ca") and pf.get("tls_cert") and pf.get("tls_key"), cw,
                    f"{probe}: lidarcast-client --health with --tls_ca/--tls_cert/--tls_key")
    c.check(ct.get("readinessProbe"), cw, "a readinessProbe")
    return dict(grpc_port=grpc_port, metrics_port=metrics_port)


def check_k8s_proxy(c, cw, mounts, volumes, config_maps):
    cfg = None
    for m in mounts.values():
        v = volumes.get(m.get("name"), {})
        if "configMap" in v:
            _, cm = config_maps.get(v["configMap"].get("name"), (None, {}))
            cfg = (cm.get("data") or {}).get("haproxy.cfg")
    if not c.check(cfg, cw, "its haproxy.cfg ConfigMap is in deploy/k8s"):
        return None
    try:
        for p in haproxy_tls_problems(haproxy_preprocess(cfg, set())):
            c.fail(cw, "haproxy.cfg: " + p)
    except ValueError as e:
        c.fail(cw, "haproxy.cfg: " + str(e))
    for path in re.findall(r"(?:crt|ca-file)\s+(\S+)", cfg):
        c.check(secret_mount_of(path.strip('"'), mounts, volumes), cw,
                f"haproxy.cfg's {path} lies in a mounted Secret")
    return cfg


def peer_is_prometheus(peer):
    labels = (peer.get("podSelector") or {}).get("matchLabels") or {}
    return any("prometheus" in str(v) for v in labels.values())


def peer_is_client(peer, proxy_labels):
    labels = (peer.get("podSelector") or {}).get("matchLabels") or {}
    if not labels:
        return False
    if any("client" in str(k) or "ingress" in str(k) or "ingress" in str(v)
           for k, v in labels.items()):
        return True
    return any(all(pl.get(k) == v for k, v in labels.items()) for pl in proxy_labels)


def check_pod_policies(c, pod, policies, allowed):
    """allowed: {port number: predicate a peer allowed to reach that port satisfies}."""
    where = pod["where"]
    selecting = [(rel, p) for rel, p in policies
                 if selector_matches((p.get("spec") or {}).get("podSelector"), pod["labels"])]
    ingress = [(rel, p) for rel, p in selecting
               if "Ingress" in ((p.get("spec") or {}).get("policyTypes") or ["Ingress"])]
    if not c.check(ingress, where, "no NetworkPolicy with Ingress rules selects these pods"):
        return
    names = pod["ports"]
    for rel, p in ingress:
        pw = f"{rel} NetworkPolicy/{p['metadata'].get('name')}"
        for i, rule in enumerate((p.get("spec") or {}).get("ingress") or []):
            rw = f"{pw} ingress[{i}]"
            peers, ports = rule.get("from"), rule.get("ports")
            if not c.check(peers, rw, "names its sources (`from`; none means everyone)"):
                continue
            if not c.check(ports, rw, "names its ports (none means every port)"):
                continue
            for port in ports:
                number = names.get(port.get("port"), port.get("port"))
                if not c.check(number in allowed, rw,
                               f"port {port.get('port')} is not one these pods serve"):
                    continue
                for peer in peers:
                    c.check("ipBlock" not in peer and allowed[number](peer), rw,
                            f"port {number} is open to {peer}: only "
                            + ("Prometheus" if allowed[number] is peer_is_prometheus
                               else "clients and the proxy"))


# ---------------------------------------------------------------------------------------------
# docker-compose.yml, Prometheus, Grafana, HAProxy.


def env_dict(env):
    if isinstance(env, list):
        return dict(e.split("=", 1) if "=" in e else (e, None) for e in env)
    return {k: (None if v is None else str(v)) for k, v in (env or {}).items()}


def check_compose(c, root, version):
    path = os.path.join(root, "deploy", "docker-compose.yml")
    rel = "deploy/docker-compose.yml"
    try:
        with open(path) as f:
            compose = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as e:
        c.fail(rel, f"cannot read: {e}")
        return {}
    services = compose.get("services") or {}
    networks = compose.get("networks") or {}
    top_secrets = compose.get("secrets") or {}
    c.check(services, rel, "no services")
    servers = {}
    for name, s in services.items():
        sw = f"{rel} service {name}"
        image = s.get("image")
        base = check_image(c, sw, image, version) if c.check(image, sw, "names a pinned image") \
            else None
        c.check(s.get("read_only") is True, sw, "read_only: true")
        c.check("ALL" in (s.get("cap_drop") or []), sw, "cap_drop: [ALL]")
        c.check(not s.get("cap_add"), sw, "no cap_add")
        c.check(any(str(o).replace("=", ":") in ("no-new-privileges", "no-new-privileges:true")
                    for o in s.get("security_opt") or []), sw,
                "security_opt: no-new-privileges:true")
        user = str(s.get("user", ""))
        c.check(user and user.split(":")[0] not in ("0", "root"), sw, "user: a non-root user")
        c.check(not s.get("privileged"), sw, "not privileged")
        c.check(s.get("network_mode") != "host", sw, "not on the host's network")
        tmpfs = s.get("tmpfs") or []
        tmpfs = [tmpfs] if isinstance(tmpfs, str) else tmpfs
        c.check(any(str(t).split(":")[0] == "/tmp" for t in tmpfs), sw, "tmpfs for /tmp")
        c.check(s.get("mem_limit") or ((s.get("deploy") or {}).get("resources") or {}).get(
            "limits"), sw, "a memory limit")
        for v in s.get("volumes") or []:
            src = v if isinstance(v, str) else str(v.get("source", ""))
            c.check("docker.sock" not in src, sw, "no Docker socket mounted")
        targets = {}
        for sec in s.get("secrets") or []:
            source = sec if isinstance(sec, str) else sec.get("source")
            target = sec if isinstance(sec, str) else sec.get("target", source)
            c.check(source in top_secrets, sw, f"secret {source} is defined at the top level")
            targets[target if target.startswith("/") else "/run/secrets/" + target] = source
        env = env_dict(s.get("environment"))
        if base == "lidarcast":
            servers[name] = check_compose_server(c, sw, s, targets, networks)
        elif base == "grafana":
            c.check("GF_SECURITY_ADMIN_PASSWORD" not in env, sw,
                    "no GF_SECURITY_ADMIN_PASSWORD in the file: the password comes from a secret")
            pw = env.get("GF_SECURITY_ADMIN_PASSWORD__FILE")
            c.check(pw and pw in targets, sw,
                    "GF_SECURITY_ADMIN_PASSWORD__FILE names a mounted secret")
            c.check(str(env.get("GF_AUTH_ANONYMOUS_ENABLED", "")).lower() == "false", sw,
                    "GF_AUTH_ANONYMOUS_ENABLED: false")
            c.check(str(env.get("GF_USERS_ALLOW_SIGN_UP", "")).lower() == "false", sw,
                    "GF_USERS_ALLOW_SIGN_UP: false")
        elif base == "haproxy":
            check_compose_proxy(c, root, sw, s, env, targets)
        if base in ("prometheus", "grafana"):
            for p in s.get("ports") or []:
                c.check(str(p).startswith("127.0.0.1:"), sw,
                        f"port {p}: published on loopback only (no authentication in front)")
    c.check(servers, rel, "no lidarcast-server service")
    for key, sec in top_secrets.items():
        f = str((sec or {}).get("file", ""))
        c.check(f.startswith("./secrets/") and os.path.basename(f) in SECRET_FILES, rel,
                f"secret {key}: a file of deploy/secrets/ that make-dev-secrets.sh makes ({f})")

    prom_path = os.path.join(root, "deploy", "prometheus", "prometheus.yml")
    try:
        with open(prom_path) as f:
            prom = yaml.safe_load(f) or {}
        targets = {t for job in prom.get("scrape_configs") or []
                   for sc in job.get("static_configs") or [] for t in sc.get("targets") or []}
        for name, (grpc_port, metrics_port) in servers.items():
            c.check(f"{name}:{metrics_port}" in targets, "deploy/prometheus/prometheus.yml",
                    f"scrapes {name}'s metrics port {metrics_port}")
            c.check(f"{name}:{grpc_port}" not in targets, "deploy/prometheus/prometheus.yml",
                    f"does not scrape {name}'s gRPC port")
    except (OSError, yaml.YAMLError) as e:
        c.fail("deploy/prometheus/prometheus.yml", f"cannot read: {e}")

    for dirpath, _, names in os.walk(os.path.join(root, "deploy", "grafana")):
        for n in names:
            p = os.path.join(dirpath, n)
            text = open(p, errors="replace").read()
            rp = os.path.relpath(p, root)
            c.check(not re.search(r"admin_password\s*[=:]", text), rp, "no admin password")
            c.check(not re.search(r"(?s)\[auth\.anonymous\][^\[]*enabled\s*=\s*true", text), rp,
                    "anonymous access off")
    return services


def check_compose_server(c, sw, s, targets, networks):
    flags = parse_flags(s.get("command") or [])
    c.server_flags.update({f: sw for f in flags})
    for f in TLS_FLAGS:
        if c.check(flags.get(f), sw, f"--{f} is set (TLS, mTLS and tokens on by default)"):
            c.check(flags[f] in targets, sw, f"--{f} {flags[f]} is a mounted secret")
    c.check(not s.get("ports"), sw, "publishes no port: clients come through the proxy")
    for n in s.get("networks") or []:
        c.check((networks.get(n) or {}).get("internal") is True, sw,
                f"network {n} is internal: true")
    limit = compose_bytes(s.get("mem_limit", 0)) or 0
    need = LOADED_SERVER_BYTES + int(flags.get("max_unwritten_mb", DEFAULT_UNWRITTEN_MB)) * 2**20
    c.check(limit >= need, sw, f"mem_limit covers the documented {LOADED_SERVER_BYTES / 1e9} GB "
            f"under load plus --max_unwritten_mb ({need / 2**20:.0f} MiB)")
    threads = int(flags.get("threads", 0))
    c.check(1 <= threads <= math.ceil(float(s.get("cpus", threads or 1))), sw,
            f"--threads ({threads}) set, at most cpus")
    grpc_port = int(str(flags.get("address", "0.0.0.0:50051")).rsplit(":", 1)[1])
    metrics_port = int(flags.get("metrics_port", 9464))
    c.check(metrics_port not in (0, grpc_port), sw, "/metrics on its own port")
    return grpc_port, metrics_port


def check_compose_proxy(c, root, sw, s, env, targets):
    c.check("LIDARCAST_PROXY_PLAINTEXT" not in env, sw,
            "LIDARCAST_PROXY_PLAINTEXT is not set (TLS on)")
    cfg = None
    for v in s.get("volumes") or []:
        src, dst = (v.split(":")[:2] if isinstance(v, str) else (v.get("source"), v.get("target")))
        if str(dst).endswith("haproxy.cfg"):
            cfg = os.path.normpath(os.path.join(root, "deploy", src))
    if not c.check(cfg and os.path.exists(cfg), sw, "mounts a haproxy.cfg of deploy/haproxy"):
        return
    text = open(cfg).read()
    rel = os.path.relpath(cfg, root)
    try:
        for p in haproxy_tls_problems(haproxy_preprocess(text, set(env))):
            c.fail(rel, p)
    except ValueError as e:
        c.fail(rel, str(e))
    tls_dir = env.get("LIDARCAST_PROXY_TLS_DIR") or "/run/secrets"
    for f in ("proxy.pem", "ca.crt"):
        c.check(f"{tls_dir}/{f}" in targets, sw, f"{tls_dir}/{f} is a mounted secret")


# ---------------------------------------------------------------------------------------------
# Dockerfile and the repository.


def check_dockerfile(c, root):
    rel = "Dockerfile"
    try:
        text = open(os.path.join(root, rel)).read()
    except OSError as e:
        c.fail(rel, f"cannot read: {e}")
        return
    joined = re.sub(r"\\\n", " ", text)
    lines = [l.strip() for l in joined.splitlines() if l.strip() and not l.strip().startswith("#")]
    stages = [i for i, l in enumerate(lines) if l.upper().startswith("FROM ")]
    final = lines[stages[-1]:] if stages else lines
    users = [l.split(None, 1)[1] for l in final if l.upper().startswith("USER ")]
    c.check(users and re.fullmatch(r"[1-9]\d*(:[1-9]\d*)?", users[-1]), rel,
            "the final stage's USER is a numeric non-root uid (uid:gid)")
    for l in lines:
        if l.upper().startswith(("COPY ", "ADD ")):
            c.check(not re.search(r"secrets|\.key\b|\.pem\b", l), rel, f"'{l}' copies no secret")
        if l.upper().startswith(("ENV ", "ARG ")):
            c.check(not re.search(r"(?i)(password|token|secret)\w*\s*=\s*\S", l), rel,
                    f"'{l}' bakes no credential into the image")
    cmd = [l for l in final if l.upper().startswith("CMD ")]
    if cmd:
        c.server_flags.update({f: rel for f in re.findall(r'"--(\w+)', cmd[-1])})
    for f in TLS_FLAGS:
        c.check(cmd and f"--{f}" in cmd[-1], rel, f"the default CMD sets --{f}")
    try:
        ignore = [line.strip() for line in open(os.path.join(root, ".dockerignore"))
                  if line.strip() and not line.strip().startswith("#")]
    except OSError:
        ignore = []
    for path in ("deploy/secrets/tokens", "deploy/secrets/server.key", "build/CMakeCache.txt",
                 "out/demo/x.bin", ".git/config", "core/lidarcast/geometry/tls.key"):
        c.check(dockerignore_excludes(ignore, path), ".dockerignore",
                f"keeps {path} out of the build context")
    for path in ("CMakeLists.txt", "core/lidarcast/geometry/chamfer.cc", "server/CMakeLists.txt",
                 "scripts/setup.sh", "models/fusion-hdl64e-64x2048.lcm"):
        c.check(not dockerignore_excludes(ignore, path), ".dockerignore",
                f"sends {path}, which the image's build needs")
    if shutil.which("git") and os.path.isdir(os.path.join(root, ".git")):
        r = run(["git", "-C", root, "check-ignore", "-q", "deploy/secrets/tokens"])
        c.check(r.returncode == 0, ".gitignore", "git ignores deploy/secrets/")
        tracked = run(["git", "-C", root, "ls-files", "deploy/secrets"]).stdout.split()
        c.check(not tracked, "deploy/secrets", f"no file of it is tracked ({tracked})")


def dockerignore_excludes(patterns, path):
    """Whether Docker leaves path out of the build context: the last pattern that matches the
    path or one of its parent folders decides; '!' patterns put paths back, '**' spans folders."""
    def matches(pattern, p):
        regex = ""
        i = 0
        while i < len(pattern):
            if pattern.startswith("**", i):
                regex += ".*"
                i += 2
                if pattern.startswith("/", i):
                    regex += "/?"
                    i += 1
            elif pattern[i] == "*":
                regex += "[^/]*"
                i += 1
            elif pattern[i] == "?":
                regex += "[^/]"
                i += 1
            else:
                regex += re.escape(pattern[i])
                i += 1
        return re.fullmatch(regex, p) is not None
    parts = path.split("/")
    prefixes = ["/".join(parts[:k]) for k in range(1, len(parts) + 1)]
    excluded = False
    for raw in patterns:
        negate = raw.startswith("!")
        pattern = raw[1:] if negate else raw
        pattern = pattern.strip("/")
        if any(matches(pattern, p) for p in prefixes):
            excluded = not negate
    return excluded


def check_no_key_material(c, root):
    for base in ("deploy", "Dockerfile", ".dockerignore"):
        p = os.path.join(root, base)
        paths = [p] if os.path.isfile(p) else [
            os.path.join(d, n) for d, _, ns in os.walk(p) for n in ns
            if os.path.relpath(d, root).split(os.sep)[:2] != ["deploy", "secrets"]]
        for path in paths:
            try:
                text = open(path, errors="replace").read()
            except OSError:
                continue
            c.check(not re.search(r"-----BEGIN [A-Z ]*PRIVATE KEY-----", text),
                    os.path.relpath(path, root), "holds no private key")


# ---------------------------------------------------------------------------------------------
# make-dev-secrets.sh, and the HAProxy configurations against its output.


def openssl(*args):
    return run(["openssl", *args])


def check_dev_secrets(c, root, proxies, build):
    where = "deploy/make-dev-secrets.sh"
    script = os.path.join(root, where)
    if not c.check(os.access(script, os.X_OK), where, "exists and is executable"):
        return
    if not c.check(shutil.which("openssl"), where, "openssl is installed (needed to check it)"):
        return
    tmp = tempfile.mkdtemp(prefix="deploy-files-check.")
    try:
        out = os.path.join(tmp, "secrets")
        r = run(["bash", script, "--out", out, "--days", "2"])
        if not c.check(r.returncode == 0, where, f"runs (exit {r.returncode}): {r.stderr.strip()}"):
            return
        for f in SECRET_FILES:
            c.check(os.path.isfile(os.path.join(out, f)), where, f"makes {f}")
        c.check(os.stat(out).st_mode & 0o777 == 0o700, where, "the directory is 0700")
        c.check(os.stat(os.path.join(out, "ca.key")).st_mode & 0o077 == 0, where,
                "ca.key is readable by its owner only")
        p = lambda f: os.path.join(out, f)  # noqa: E731
        for cert in ("server.crt", "client.crt", "proxy.pem"):
            r = openssl("verify", "-CAfile", p("ca.crt"), p(cert))
            c.check(r.returncode == 0 and ": OK" in r.stdout, where,
                    f"{cert} verifies against ca.crt: {r.stdout.strip()} {r.stderr.strip()}")
            r = openssl("x509", "-in", p(cert), "-noout", "-checkend", "3600")
            c.check(r.returncode == 0, where, f"{cert} is valid for the next hour")
        for cert, key in (("server.crt", "server.key"), ("client.crt", "client.key"),
                          ("proxy.pem", "proxy.pem")):
            a = openssl("x509", "-in", p(cert), "-noout", "-pubkey").stdout
            b = openssl("pkey", "-in", p(key), "-pubout").stdout
            c.check(a and a == b, where, f"{key} is the key of {cert}")
        text = openssl("x509", "-in", p("server.crt"), "-noout", "-ext",
                       "subjectAltName,extendedKeyUsage").stdout
        for name in ("DNS:localhost", "DNS:lidarcast", "IP Address:127.0.0.1"):
            c.check(name in text, where, f"server.crt has the SAN {name}")
        c.check("TLS Web Server Authentication" in text and "TLS Web Client Authentication"
                in text, where, "server.crt is for server and client auth (the HEALTHCHECK)")
        text = openssl("x509", "-in", p("client.crt"), "-noout", "-ext",
                       "subjectAltName,extendedKeyUsage").stdout
        c.check("DNS:" in text and "TLS Web Client Authentication" in text, where,
                "client.crt names its client in a SAN and is for client auth")
        lines = [l.split() for l in open(p("tokens")).read().splitlines()
                 if l.strip() and not l.startswith("#")]
        token = lines[0][1] if lines and len(lines[0]) == 3 else ""
        c.check(len(lines) == 1 and re.fullmatch(r"[0-9a-f]{64}", token), where,
                "tokens holds one `IDENTITY TOKEN PREFIX` line with a 32-byte hex token")
        c.check(open(p("client.token")).read().strip() == token, where,
                "client.token holds that token")
        c.check(len(open(p("grafana-admin-password")).read().strip()) >= 16, where,
                "grafana-admin-password holds a password of 16+ characters")
        r = run(["bash", script, "--out", out])
        c.check(r.returncode != 0 and "refus" in r.stderr, where,
                "refuses to overwrite without --force")
        c.check(open(p("tokens")).read().split()[-2] == token, where,
                "a refused run leaves the files as they were")
        r = run(["bash", script, "--out", out, "--force", "--days", "2"])
        c.check(r.returncode == 0 and open(p("tokens")).read().split()[-2] != token, where,
                "--force makes new files")
        check_haproxy_configs(c, root, out, proxies)
        if build:
            check_real_binaries(c, root, build, out, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def check_haproxy_configs(c, root, secrets, proxies):
    haproxy = shutil.which("haproxy")
    if not haproxy:
        c.notes.append("haproxy not installed: `haproxy -c` of the configurations skipped")
        return
    env = dict(os.environ, LIDARCAST_PROXY_BIND="127.0.0.1:18080",
               LIDARCAST_REPLICA_1="127.0.0.1:50051", LIDARCAST_REPLICA_2="127.0.0.1:50052",
               LIDARCAST_REPLICA_3="127.0.0.1:50053", LIDARCAST_PROXY_TLS_DIR=secrets)
    env.pop("LIDARCAST_PROXY_PLAINTEXT", None)
    cfg = os.path.join(root, "deploy", "haproxy", "haproxy.cfg")
    r = run([haproxy, "-c", "-f", cfg], env=env)
    c.check(r.returncode == 0, "deploy/haproxy/haproxy.cfg",
            f"`haproxy -c` passes with TLS and make-dev-secrets.sh's files: {r.stderr[-600:]}")
    r = run([haproxy, "-c", "-f", cfg], env=dict(env, LIDARCAST_PROXY_PLAINTEXT="1"))
    c.check(r.returncode == 0, "deploy/haproxy/haproxy.cfg",
            f"`haproxy -c` passes with LIDARCAST_PROXY_PLAINTEXT: {r.stderr[-600:]}")
    # The Kubernetes proxy: its Secret's keys laid out as its volume's items say, under a
    # temporary directory standing in for the mount path.
    pem = open(os.path.join(secrets, "proxy.pem")).read()
    end_of_certs = pem.rindex("-----END CERTIFICATE-----") + len("-----END CERTIFICATE-----\n")
    content = {"tls.crt": pem[:end_of_certs], "tls.key": pem[end_of_certs:],
               "ca.crt": open(os.path.join(secrets, "ca.crt")).read()}
    for pod in proxies:
        cfg_text = pod.get("config")
        if not cfg_text:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            for mp, m in pod["mounts"].items():
                v = pod["volumes"].get(m.get("name"), {})
                if "secret" not in v:
                    continue
                d = os.path.join(tmp, mp.strip("/").replace("/", "_"))
                os.makedirs(d)
                items = v["secret"].get("items") or [{"key": k, "path": k} for k in content]
                for it in items:
                    with open(os.path.join(d, it["path"]), "w") as f:
                        f.write(content.get(it["key"], ""))
                cfg_text = cfg_text.replace(mp.rstrip("/") + "/", d + "/")
            path = os.path.join(tmp, "haproxy.cfg")
            with open(path, "w") as f:
                f.write(cfg_text)
            r = run([haproxy, "-c", "-f", path], env=env)
            c.check(r.returncode == 0, pod["where"],
                    "`haproxy -c` passes on its ConfigMap with its Secret's files laid out: "
                    f"{r.stderr[-600:]}")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def check_real_binaries(c, root, build, secrets, tmp):
    where = "real binaries"
    server_bin = os.path.join(build, "server", "lidarcast-server")
    client_bin = os.path.join(build, "client", "lidarcast-client")
    if not c.check(os.access(server_bin, os.X_OK) and os.access(client_bin, os.X_OK), where,
                   f"{server_bin} and {client_bin} exist"):
        return
    known = set(re.findall(r"^\s+--(\w+)", run([server_bin, "--helpfull"]).stdout, re.M))
    for flag, used in sorted(c.server_flags.items()):
        c.check(flag in known, used, f"--{flag} is a flag of {server_bin}")
    p = lambda f: os.path.join(secrets, f)  # noqa: E731
    port, metrics, proxy_port = free_port(), free_port(), free_port()
    procs = []
    try:
        log = open(os.path.join(tmp, "server.log"), "w")
        procs.append(subprocess.Popen(
            [server_bin, "--model", os.path.join(root, "models", "fusion-hdl64e-64x2048.lcm"),
             "--baselines_only", "--address", f"127.0.0.1:{port}", "--metrics_address",
             "127.0.0.1", "--metrics_port", str(metrics), "--threads", "1",
             "--tls_cert", p("server.crt"), "--tls_key", p("server.key"),
             "--tls_client_ca", p("ca.crt"), "--auth_tokens", p("tokens"),
             "--drain_grace_s", "1"],
            stdout=log, stderr=subprocess.STDOUT))
        client_tls = ["--tls_ca", p("ca.crt"), "--tls_cert", p("client.crt"),
                      "--tls_key", p("client.key"), "--tls_server_name", "lidarcast"]
        # The image's HEALTHCHECK: the server's own certificate as the client's.
        health = [client_bin, "--target", f"127.0.0.1:{port}", "--health", "--deadline_ms",
                  "2000", "--tls_server_name", "lidarcast", "--tls_ca", p("ca.crt"),
                  "--tls_cert", p("server.crt"), "--tls_key", p("server.key")]
        deadline = time.time() + 60
        while run(health).returncode != 0 and time.time() < deadline:
            if procs[0].poll() is not None:
                break
            time.sleep(0.3)
        ok = run(health).returncode == 0
        if not c.check(ok, where, "the server with TLS, mTLS and tokens passes the image's "
                       "HEALTHCHECK: " + open(os.path.join(tmp, "server.log")).read()[-800:]):
            return
        targets = [("direct", f"127.0.0.1:{port}")]
        if shutil.which("haproxy"):
            env = dict(os.environ, LIDARCAST_PROXY_BIND=f"127.0.0.1:{proxy_port}",
                       LIDARCAST_REPLICA_1=f"127.0.0.1:{port}",
                       LIDARCAST_REPLICA_2=f"127.0.0.1:{port}",
                       LIDARCAST_REPLICA_3=f"127.0.0.1:{port}", LIDARCAST_PROXY_TLS_DIR=secrets)
            env.pop("LIDARCAST_PROXY_PLAINTEXT", None)
            hlog = open(os.path.join(tmp, "haproxy.log"), "w")
            procs.append(subprocess.Popen(
                ["haproxy", "-db", "-f", os.path.join(root, "deploy", "haproxy", "haproxy.cfg")],
                env=env, stdout=hlog, stderr=subprocess.STDOUT))
            targets.append(("through the proxy", f"127.0.0.1:{proxy_port}"))
        for name, target in targets:
            base = [client_bin, "--target", target, "--deadline_ms", "3000"]
            deadline = time.time() + 20
            while run(base + ["--health"] + client_tls).returncode != 0 and \
                    time.time() < deadline:
                time.sleep(0.3)
            r = run(base + ["--info", "--auth_token_file", p("client.token")] + client_tls)
            c.check(r.returncode == 0 and "sensor" in r.stdout, where,
                    f"{name}: a client with a certificate and the token is served: "
                    f"{r.stdout[-300:]}{r.stderr[-300:]}")
            r = run(base + ["--info"] + client_tls)
            c.check(r.returncode != 0 and "UNAUTHENTICATED" in r.stdout + r.stderr, where,
                    f"{name}: a client without the token gets UNAUTHENTICATED")
            r = run(base + ["--health", "--tls_ca", p("ca.crt"), "--tls_server_name", "lidarcast"])
            c.check(r.returncode != 0, where, f"{name}: a client without a certificate is refused")
            r = run(base + ["--health"])
            c.check(r.returncode != 0, where, f"{name}: a plaintext client is refused")
    finally:
        for proc in procs:
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def main():
    if len(sys.argv) not in (2, 3):
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    root = os.path.abspath(sys.argv[1])
    build = os.path.abspath(sys.argv[2]) if len(sys.argv) == 3 else None
    c = Checks()
    version = "0.1.0"
    try:
        m = re.search(r"project\(\s*lidarcast\s+VERSION\s+([0-9.]+)",
                      open(os.path.join(root, "CMakeLists.txt")).read())
        version = m.group(1) if m else version
    except OSError:
        pass
    _, proxies = check_k8s(c, root, version)
    check_compose(c, root, version)
    check_dockerfile(c, root)
    check_no_key_material(c, root)
    check_dev_secrets(c, root, proxies, build)
    for f in c.failed:
        print("FAIL: " + f)
    for n in c.notes:
        print("note: " + n)
    print(f"deploy_files_check: {c.passed} passed, {len(c.failed)} failed")
    return 1 if c.failed else 0


if __name__ == "__main__":
    sys.exit(main())
