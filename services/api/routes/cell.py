"""``/cell``: the cell description (robot, tool, panels, nests, cameras, obstacles), read only."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response

from services.api import problems
from services.api.deps import ConfigDep, LinkDep, ViewerDep
from services.api.models import Cell, Frame3D, PanelSize, Scene3D, Scene3DOut, Shape3D, respond
from services.common.scene3d import ROOT

router = APIRouter(prefix="/cell", tags=["cell"])


@router.get("", response_model=Cell, responses=problems.responses(401, 403))
async def get_cell(config: ConfigDep, _user: ViewerDep) -> Response:
    """The nominal cell description every service reads (services/common/config: the cell file's description)."""
    return respond(config.description)


@router.get("/scene", response_model=Scene3DOut, responses=problems.responses(401, 403))
async def get_scene(link: LinkDep, _user: ViewerDep) -> Response:
    """The cell in 3D for the operator page's view: shapes in named frames (services/common/scene3d)."""
    view = link.view
    assert view is not None  # create_app gives the link its view
    shapes = [Shape3D(name=s.name, frame=s.frame, kind=s.kind, size=list(s.size), p=list(s.p), q=list(s.q),
                      rgba=list(s.rgba)) for s in [*view.robot_shapes(), *view.cell_shapes()]]
    frames = [Frame3D(parent=t.parent, child=t.child, p=list(t.p), q=list(t.q)) for t in view.static_transforms()]
    panels = {p.name: PanelSize(size=list(p.size), thickness=p.thickness) for p in view.cell.description.panels}
    return respond(Scene3D(root=ROOT, links=view.link_names, shapes=shapes, frames=frames, panels=panels))
