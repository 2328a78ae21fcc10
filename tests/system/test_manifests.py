"""The Kubernetes manifests in deploy/ validate against the Kubernetes schemas
(kubernetes-validate, strict: unknown fields fail) and say what DEPLOY.md says."""
from pathlib import Path

import kubernetes_validate
import pytest
import yaml

DEPLOY = Path(__file__).resolve().parents[2] / "deploy"
DOCS = DEPLOY.parent / "docs" / "DEPLOY.md"
MANIFESTS = sorted(DEPLOY.glob("*.yaml"))


def documents():
    for path in MANIFESTS:
        for doc in yaml.safe_load_all(path.read_text()):
            if doc:
                yield path.name, doc


@pytest.mark.parametrize("name,doc", list(documents()), ids=lambda v: v if isinstance(v, str) else v["kind"])
def test_manifest_is_valid(name, doc):
    kubernetes_validate.validate(doc, kubernetes_validate.latest_version(), strict=True)


def kinds() -> dict:
    return {doc["kind"]: doc for _, doc in documents()}


def test_deployment_is_locked_down_and_sized():
    k = kinds()
    assert {"Deployment", "Service", "HorizontalPodAutoscaler", "PodDisruptionBudget"} <= set(k)
    pod = k["Deployment"]["spec"]["template"]["spec"]
    c = pod["containers"][0]
    assert c["securityContext"]["readOnlyRootFilesystem"] is True
    assert c["securityContext"]["allowPrivilegeEscalation"] is False
    assert pod["securityContext"]["runAsNonRoot"] is True
    mounts = {m["mountPath"] for m in c["volumeMounts"]}
    assert {"/data", "/tmp"} <= mounts          # the numba cache is copied to /tmp
    res = c["resources"]
    assert set(res) == {"requests", "limits"} and res["limits"]["memory"]
    # the figures DEPLOY.md gives for a replica are the manifest's
    text = DOCS.read_text()
    for value in (res["requests"]["memory"], res["limits"]["memory"], res["limits"]["cpu"]):
        assert f"`{value}`" in text, f"DEPLOY.md does not state {value}"
    assert pod["terminationGracePeriodSeconds"] > 30     # > uvicorn's graceful drain


def test_replicas_share_the_redis_store_with_durable_writes():
    docs = [doc for _, doc in documents()]
    redis = next(d for d in docs if d["kind"] == "StatefulSet")
    service = next(d for d in docs if d["kind"] == "Service"
                   and d["metadata"]["name"] == redis["spec"]["serviceName"])
    port = service["spec"]["ports"][0]["port"]
    env = {e["name"]: e.get("value") for e in kinds()["Deployment"]["spec"]["template"]
           ["spec"]["containers"][0]["env"]}
    assert env["PLANNER_STORE_URL"] == f"redis://{service['metadata']['name']}:{port}/0"
    args = redis["spec"]["template"]["spec"]["containers"][0]["args"]
    assert args[args.index("--appendonly") + 1] == "yes"
    assert args[args.index("--appendfsync") + 1] == "always"
    assert redis["spec"]["volumeClaimTemplates"]
