"""``cerlp-vln doctor`` on this machine: the offline defaults run, the missing weights are named."""

from __future__ import annotations

import json

from cerlp_vln.cli import main


def test_doctor_exits_0_here_and_names_the_missing_weights(capsys):
    assert main(["doctor", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    checks = {c["name"]: c for c in out["checks"]}
    assert out["offline_defaults_run"] is True
    assert checks["renderer"]["ok"] and " ms" in checks["renderer"]["detail"]
    assert checks["DCLP weights"]["ok"] and "SHA-256" in checks["DCLP weights"]["detail"]
    # No model hub is reachable here and no weights ship: both are named, with how to get them.
    clip, depth = checks["CLIP weights"], checks["Depth Anything weights"]
    assert not clip["ok"] and "laion2b_s34b_b79k" in clip["detail"] and "--clip-weights" in clip["detail"]
    assert not depth["ok"] and "huggingface-cli download depth-anything/Depth-Anything-V2-Small-hf" in depth["detail"]
    assert not clip["required"] and not depth["required"]
    assert set(checks) == {"renderer", "DCLP weights", "CLIP weights", "Depth Anything weights", "rclpy", "GPU"}
    # The one-screen form says the same, one line per check (and ok / NO / - marks).
    from cerlp_vln.app.doctor import Check
    from cerlp_vln.commands.doctor import screen

    text = screen([Check(**c) for c in out["checks"]])
    assert len(text) == 7 and text[-1].endswith("can run: make run")
    assert any(line.startswith(" -  CLIP weights") and "not found" in line for line in text)
    broken = [Check(**{**c, "ok": False}) if c["name"] == "renderer" else Check(**c) for c in out["checks"]]
    assert screen(broken)[0].startswith("NO  renderer") and "CANNOT run" in screen(broken)[-1]
