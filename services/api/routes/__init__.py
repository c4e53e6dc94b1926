"""One module per resource; ``api_router`` gathers those under ``/api/v1``."""

from fastapi import APIRouter

from services.api.routes import auth, cell, ft, health, jobs, motion, process, recordings, vision, ws

api_router = APIRouter()
for _module in (health, process, jobs, motion, vision, ft, cell, recordings, auth, ws):
    api_router.include_router(_module.router)
