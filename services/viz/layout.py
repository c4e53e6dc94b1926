"""The Foxglove layout of the cell (``docs/foxglove/panel-cell.json``): the live view and the recordings in one.

3D (robot, cell, parts, path, force) beside both cameras; the wrench plotted; the process state's transitions and
the last state's fields. Every topic it names is one the viz service advertises and a recording carries.
``python -m services.viz.layout > docs/foxglove/panel-cell.json`` writes it; a test keeps the file equal to this.
"""

from __future__ import annotations

import json
import sys

import foxglove.layouts as fl

from services.common import foxglove_scene as fx
from services.common.scene3d import ROOT

CAMERAS = ("gripper", "overhead")
SCENE_TOPICS = (fx.ROBOT_TOPIC, fx.CELL_TOPIC, fx.PARTS_TOPIC, fx.PATH_TOPIC, fx.WRENCH_SCENE_TOPIC)


def _three_d() -> fl.ThreeDeePanel:
    topics: dict[str, fl.BaseRendererTopicSettings] = {
        t: fl.BaseRendererSceneUpdateTopicSettings(visible=True) for t in SCENE_TOPICS}
    camera = fl.ThreeDeeCameraState(distance=9.0, perspective=True, phi=55.0, theta_offset=-40.0,
                                    target=(0.0, 0.0, 0.8), target_offset=(0.0, 0.0, 0.0),
                                    target_orientation=(0.0, 0.0, 0.0, 1.0), fovy=45.0, near=0.05, far=200.0)
    return fl.ThreeDeePanel(title="Cell", config=fl.ThreeDeeConfig(topics=topics, fixed_frame=ROOT, follow_tf=ROOT,
                                                                  camera_state=camera))


def _camera(name: str) -> fl.ImagePanel:
    mode = fl.ImageModeConfig(image_topic=fx.image_topic(name), calibration_topic=fx.calibration_topic(name))
    return fl.ImagePanel(title=f"Camera {name}", config=fl.ImageConfig(image_mode=mode))


def _wrench() -> fl.PlotPanel:
    series = [fl.PlotSeries(value=f"/ft/wrench.force[{i}]", label=f"F{axis} [N]") for i, axis in enumerate("xyz")]
    return fl.PlotPanel(title="Force", config=fl.PlotConfig(paths=series, show_legend=True))


def _state() -> fl.StateTransitionsPanel:
    series = [fl.StateTransitionsSeries(value="/process/state.state", label="state"),
              fl.StateTransitionsSeries(value="/process/state.packml", label="PackML")]
    return fl.StateTransitionsPanel(title="Process", config=fl.StateTransitionsConfig(paths=series))


def layout() -> fl.Layout:
    def item(content: fl.BasePanel | fl.SplitContainer, proportion: float = 1.0) -> fl.SplitItem:
        return fl.SplitItem(proportion=proportion, content=content)

    cameras = fl.SplitContainer(direction="column", items=[item(_camera(c)) for c in CAMERAS])
    top = fl.SplitContainer(direction="row", items=[item(_three_d(), 2.0), item(cameras)])
    raw = fl.RawMessagesPanel(title="Process state", config=fl.RawMessagesConfig(topic_path="/process/state"))
    bottom = fl.SplitContainer(direction="row", items=[item(_state(), 2.0), item(_wrench(), 2.0), item(raw)])
    return fl.Layout(content=fl.SplitContainer(direction="column", items=[item(top, 3.0), item(bottom)]))


def layout_json() -> str:
    return json.dumps(json.loads(layout().to_json()), indent=2, sort_keys=True) + "\n"


if __name__ == "__main__":
    sys.stdout.write(layout_json())
