"""The tf2_msgs this workspace runs with is wire-compatible with ROS 2 Jazzy's: its
messages' RIHS01 type hashes (over name, fields and nested types: what DDS discovery
matches) equal those of the Jazzy definitions shipped in rosbags' type store. On a native
install that is the distribution's own package; in the wheel environment it is
compat/tf2_msgs, which scripts/setup.sh builds only there."""
import json
import os
from pathlib import Path

import pytest


def _share(pkg: str) -> Path:
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        d = Path(prefix) / "share" / pkg
        if (d / "package.xml").is_file():
            return d
    pytest.fail(f"{pkg} is not on AMENT_PREFIX_PATH: run 'make setup' (it builds compat/{pkg} where needed)")


@pytest.mark.parametrize("msg", ["TFMessage", "TF2Error"])
def test_type_hash_is_jazzys(msg):
    from rosbags.typesys import Stores, get_typestore
    desc = json.loads((_share("tf2_msgs") / "msg" / f"{msg}.json").read_text())
    ours = {h["type_name"]: h["hash_string"] for h in desc["type_hashes"]}
    name = f"tf2_msgs/msg/{msg}"
    assert ours[name] == get_typestore(Stores.ROS2_JAZZY).hash_rihs01(name)


def test_the_python_message_is_importable_and_nests_transforms():
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
    m = TFMessage(transforms=[TransformStamped(child_frame_id="object")])
    assert m.transforms[0].child_frame_id == "object"
