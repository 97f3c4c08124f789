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
    assert set(checks) == {"renderer", "DCLP weights", "CLIP weights", "learned perception", "decision rate",
                           "Depth Anything weights", "rclpy", "GPU"}
    # The shipped sim-trained models: named with their labels when both are there, else what is missing.
    learned = checks["learned perception"]
    assert not learned["required"]
    assert ("sim-trained CLIP (ours" in learned["detail"] if learned["ok"] else "cannot run" in learned["detail"])
    # A CLIP decision of DMR1 is timed here (random weights cost the same) against the 1 s period:
    # over it on these 2 cores, the warning says to keep the node's decisions async.
    rate = checks["decision rate"]
    assert "clip:ViT-B-32 decision (dmr1: 5 images, 15 crops) takes" in rate["detail"] and not rate["required"]
    assert rate["ok"] or "decisions: async" in rate["detail"]
    # The one-screen form says the same, one line per check (and ok / NO / - marks).
    from cerlp_vln.app.doctor import Check
    from cerlp_vln.commands.doctor import screen

    text = screen([Check(**c) for c in out["checks"]])
    assert len(text) == 9 and text[-1].endswith("can run: make run")
    assert any(line.startswith(" -  CLIP weights") and "not found" in line for line in text)
    broken = [Check(**{**c, "ok": False}) if c["name"] == "renderer" else Check(**c) for c in out["checks"]]
    assert screen(broken)[0].startswith("NO  renderer") and "CANNOT run" in screen(broken)[-1]
