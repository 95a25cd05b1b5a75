"""The access-control generator: grants read from the registry's publisher column, the router's
rules, the files it writes, and the errors it gives on bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from schemas.registry import TOPICS, key_for
from services.acl.deployment import Host, generate
from services.acl.main import main as acl_main
from services.acl.owners import EVERY_SERVICE, AclError, grants, owner_of_key, topic_grants
from services.acl.policy import access_control
from services.config import ZENOH_CONFIG_ENV, ZenohConfigError, zenoh_config_from_env
from services.key_match import key_matches


@pytest.mark.parametrize(
    ("name", "param", "owners"),
    [
        ("cmd/base_velocity", None, {"walking"}),
        ("bci/intent", None, {"ssvep"}),
        ("cmd/joints/{group}", "head", {"head"}),
        ("cmd/joints/{group}", "right_arm", {"arm"}),
        ("cmd/grasp", None, {"planner"}),
        ("sim/clock", None, {"sim"}),
        ("sim/camera/rgb", None, {"camera"}),
        ("truth/{entity}", "can", {"sim"}),
        ("diag/{service}", "ui", {"ui"}),
    ],
)
def test_each_key_is_granted_to_its_owner_only(name: str, param: str | None, owners: set[str]) -> None:
    assert owner_of_key(key_for(name, param=param)) == owners


def test_every_instance_of_every_topic_has_an_owner_and_star_rows_go_to_everyone() -> None:
    by_service = grants()
    for t in TOPICS:
        params = list(t.choices) if t.choices else [None] if t.placeholder is None else ["anything"]
        for param in params:
            key = t.key(param=param)
            holders = {s for s, gs in by_service.items() if any(key_matches(g.key_expr, key) for g in gs)}
            if t.publisher == EVERY_SERVICE and t.placeholder is None:
                assert holders == set(by_service), key
            elif t.name != "diag/{service}":
                assert len(holders) == 1, f"{key} is granted to {holders}"
                assert holders == {t.owner(param)} or t.publisher not in by_service, key


def test_a_publisher_that_is_not_a_service_name_is_refused_with_the_way_out() -> None:
    from dataclasses import replace

    row = replace(next(t for t in TOPICS if t.name == "bci/intent"), publisher="the decoder")
    with pytest.raises(AclError, match=r"'the decoder' is not a service name.*PUBLISHER_ALIASES"):
        topic_grants(row)


def test_the_rules_deny_by_default_and_allow_puts_only_on_owned_keys() -> None:
    acl = access_control(grants(["ssvep", "ui"]), ["router_robot"])
    assert acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}
    assert rules["publish_ssvep"]["flows"] == ["ingress"]
    assert "surrogate/bci/intent" in rules["publish_ssvep"]["key_exprs"]
    assert "surrogate/bci/intent" not in rules["publish_ui"]["key_exprs"]
    assert rules["deliver"]["flows"] == ["egress"] and rules["deliver"]["key_exprs"] == ["surrogate/**"]
    routers = next(s for s in acl["subjects"] if s["id"] == "routers")
    assert routers == {"id": "routers", "cert_common_names": ["router_robot"]}
    with pytest.raises(ValueError, match="must start with 'router_'"):
        access_control(grants(["ui"]), ["robot"])


def test_generate_writes_a_config_per_host_with_a_tls_link_to_the_first(tmp_path: Path) -> None:
    if shutil.which("openssl") is None:
        pytest.skip("needs openssl")
    configs = generate(tmp_path, [Host("robot", ("10.0.0.5",)), Host("operator", ("10.0.0.7",))], tls_port=7999)
    robot = json.loads(configs["robot"].read_text())
    operator = json.loads(configs["operator"].read_text())
    assert "tls/10.0.0.5:7999" in robot["listen"]["endpoints"]
    assert operator["connect"]["endpoints"] == ["tls/10.0.0.5:7999"]
    assert robot["transport"]["link"]["tls"]["enable_mtls"] is True
    dictionary = (tmp_path / "robot" / "credentials.txt").read_text().splitlines()
    users = dict(line.split(":", 1) for line in dictionary)
    sim = json.loads((tmp_path / "operator" / "clients" / "sim.json5").read_text())["transport"]["auth"]["usrpwd"]
    assert users[sim["user"]] == sim["password"]
    assert (tmp_path / "robot" / "credentials.txt").stat().st_mode & 0o077 == 0
    assert not (tmp_path / "robot" / "tls" / "ca.key").exists()  # the CA key stays out of the host folders


def test_the_command_refuses_a_bad_host_and_a_folder_in_use(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        acl_main(["generate", "--out", str(tmp_path / "a"), "--host", "robot"])
    assert "is not NAME=ADDRESS" in capsys.readouterr().err
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "old").write_text("x")
    assert acl_main(["generate", "--out", str(tmp_path / "b")]) == 2
    assert "is not empty" in capsys.readouterr().err


def test_the_zenoh_config_variable_names_the_missing_file(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv(ZENOH_CONFIG_ENV, raising=False)
    assert zenoh_config_from_env() is None
    monkeypatch.setenv(ZENOH_CONFIG_ENV, str(tmp_path / "missing.json5"))
    with pytest.raises(ZenohConfigError, match=r"SURROGATE_ZENOH_CONFIG names .*missing.json5.*not a file"):
        zenoh_config_from_env()
    present = tmp_path / "sim.json5"
    present.write_text("{}")
    monkeypatch.setenv(ZENOH_CONFIG_ENV, str(present))
    assert zenoh_config_from_env() == present


def test_the_plain_two_host_router_configs_parse_and_the_operator_dials_the_robot() -> None:
    import zenoh
    from conftest import REPO

    robot_file, operator_file = (REPO / "compose" / f"zenoh-router-{h}.json5" for h in ("robot", "operator"))
    robot, operator = (json.loads(str(zenoh.Config.from_file(str(p)))) for p in (robot_file, operator_file))
    assert robot["mode"] == operator["mode"] == "router"
    network = [e for e in robot["listen"]["endpoints"] if not e.startswith("tcp/127.0.0.1:")]
    assert operator["connect"]["endpoints"] == network, "the operator must dial the robot's network listener"
    assert robot["scouting"]["multicast"]["enabled"] is False and operator["scouting"]["multicast"]["enabled"] is False


def test_grants_follow_the_namespace_and_a_host_names_its_addresses() -> None:
    by_service = grants(["walking"], namespace="lab/robot-a")
    keys = {g.key_expr for g in by_service["walking"]}
    assert "lab/robot-a/cmd/base_velocity" in keys and "lab/robot-a/diag/walking" in keys
    assert all(k.startswith("lab/robot-a/") for k in keys)
    acl = access_control(by_service, namespace="lab/robot-a")
    assert {r["id"]: r for r in acl["rules"]}["read"]["key_exprs"] == ["lab/robot-a/**"]
    assert Host.parse("robot=10.0.0.5,robot.local") == Host("robot", ("10.0.0.5", "robot.local"))
    with pytest.raises(AclError, match="service name 'Bad-Name'"):
        grants(["Bad-Name"])
