"""deploy/k8s: every manifest valid against the Kubernetes schemas, and consistent with the image,
the settings and the routes it refers to (a probe on a route that does not exist would validate)."""

import json
import re
import tomllib
from pathlib import Path

import kubernetes_validate
import pytest
import yaml

from app.main import app
from app.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
K8S = ROOT / "deploy" / "k8s"
KUBERNETES_VERSION = "1.37.0"
KUSTOMIZATIONS = sorted(K8S.glob("**/kustomization.yaml"))


def documents(path: Path) -> list[dict]:
    return [d for d in yaml.safe_load_all(path.read_text()) if d]


def resources() -> list[Path]:
    """Every file a kustomization lists as a resource (not patches, not other kustomizations)."""
    found = []
    for kustomization in KUSTOMIZATIONS:
        for entry in yaml.safe_load(kustomization.read_text()).get("resources", []):
            path = (kustomization.parent / entry).resolve()
            if path.is_file():
                found.append(path)
    return sorted(set(found))


def by_kind(kind: str) -> dict:
    (doc,) = [d for path in resources() for d in documents(path) if d["kind"] == kind and d["metadata"]["name"].startswith("graspseg")][:1]
    return doc


def container(kind: str) -> dict:
    return by_kind(kind)["spec"]["template"]["spec"]["containers"][0]


@pytest.mark.parametrize("path", resources(), ids=lambda p: str(p.relative_to(K8S)))
def test_every_resource_is_valid_against_the_kubernetes_schemas_strictly(path):
    for doc in documents(path):
        kubernetes_validate.validate(doc, KUBERNETES_VERSION, strict=True)


def test_the_validation_rejects_a_misspelt_field():
    broken = json.loads(json.dumps(by_kind("Deployment")))
    broken["spec"]["template"]["spec"]["containers"][0]["livenesProbe"] = {"httpGet": {"path": "/healthz", "port": 8000}}
    with pytest.raises(kubernetes_validate.ValidationError):
        kubernetes_validate.validate(broken, KUBERNETES_VERSION, strict=True)


@pytest.mark.parametrize("kustomization", KUSTOMIZATIONS, ids=lambda p: str(p.relative_to(K8S)))
def test_every_file_a_kustomization_names_exists(kustomization):
    spec = yaml.safe_load(kustomization.read_text())
    named = list(spec.get("resources", [])) + [p["path"] for p in spec.get("patches", [])]
    named += [f.split("=")[-1] for g in spec.get("configMapGenerator", []) for f in g.get("files", [])]
    for entry in named:
        assert (kustomization.parent / entry).exists(), f"{kustomization}: {entry} is missing"


def test_the_overlay_changes_only_what_the_base_has():
    overlay = yaml.safe_load((K8S / "overlays" / "example" / "kustomization.yaml").read_text())
    image = container("Deployment")["image"].split(":")[0]
    assert [i["name"] for i in overlay["images"]] == [image]
    card = json.loads((ROOT / "weights" / "graspseg_dgcnn.json").read_text())
    assert [i["newTag"] for i in overlay["images"]] == [card["version"]]  # the shipped model's image
    assert [r["name"] for r in overlay["replicas"]] == [by_kind("Deployment")["metadata"]["name"]]
    merged = [g["name"] for g in overlay["configMapGenerator"] if g.get("behavior") == "merge"]
    assert merged == [by_kind("ConfigMap")["metadata"]["name"]]
    for patch in overlay["patches"]:
        target = documents(K8S / "overlays" / "example" / patch["path"])[0]
        assert target["kind"] == "Deployment" and target["metadata"]["name"] == by_kind("Deployment")["metadata"]["name"]
    for literal in overlay["configMapGenerator"][0]["literals"]:
        assert literal.split("=")[0].removeprefix("GRASPSEG_").lower() in Settings.model_fields


def test_the_deployment_matches_the_image_settings_and_routes():
    deployment = by_kind("Deployment")
    pod = deployment["spec"]["template"]["spec"]
    c = container("Deployment")
    settings = by_kind("ConfigMap")["data"]
    # every setting is one the service reads, and the port is the one the container exposes
    assert all(key.removeprefix("GRASPSEG_").lower() in Settings.model_fields for key in settings), settings
    assert c["ports"][0]["containerPort"] == int(settings["GRASPSEG_PORT"])
    assert [e["name"] for e in c["env"]] == ["GRASPSEG_API_KEY"] and "api_key" in Settings.model_fields
    # probes hit routes the app serves
    paths = set(app.openapi()["paths"])
    for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
        assert c[probe]["httpGet"]["path"] in paths, probe
    assert c["livenessProbe"]["httpGet"]["path"] == "/healthz" and c["readinessProbe"]["httpGet"]["path"] == "/readyz"
    # the user the Dockerfile runs as, a root file system that stays read-only, /tmp writable
    user = re.search(r"^USER (\d+)$", (ROOT / "Dockerfile").read_text(), re.M).group(1)
    assert pod["securityContext"]["runAsNonRoot"] is True and pod["securityContext"]["runAsUser"] == int(user)
    assert c["securityContext"]["readOnlyRootFilesystem"] is True
    assert {"name": "tmp", "mountPath": "/tmp"} in c["volumeMounts"]
    # the grace period outlasts uvicorn's drain (app/__main__.py) plus the preStop pause
    drain = int(re.search(r"timeout_graceful_shutdown=(\d+)", (ROOT / "app" / "__main__.py").read_text()).group(1))
    assert pod["terminationGracePeriodSeconds"] > drain + int(c["lifecycle"]["preStop"]["exec"]["command"][1])
    # the image tag is the shipped model's version
    card = json.loads((ROOT / "weights" / "graspseg_dgcnn.json").read_text())
    assert c["image"].endswith(f":{card['version']}")
    assert container("Job")["image"] == c["image"]
    # the autoscaler and the disruption budget select the Deployment's pods
    assert by_kind("HorizontalPodAutoscaler")["spec"]["scaleTargetRef"]["name"] == deployment["metadata"]["name"]
    selector = deployment["spec"]["selector"]["matchLabels"]
    assert by_kind("PodDisruptionBudget")["spec"]["selector"]["matchLabels"] == selector
    assert by_kind("Service")["spec"]["selector"] == selector
    assert by_kind("PodDisruptionBudget")["spec"]["minAvailable"] < by_kind("HorizontalPodAutoscaler")["spec"]["minReplicas"]


def test_the_batch_job_runs_a_project_command_over_one_shard_per_index():
    job = by_kind("Job")
    command = container("Job")["command"]
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert command[0] in scripts and scripts[command[0]] == "model.segment_files:main"
    assert job["spec"]["completionMode"] == "Indexed"
    assert int(command[command.index("--shard-count") + 1]) == job["spec"]["completions"]
    assert "--shard-index" not in command  # taken from $JOB_COMPLETION_INDEX
