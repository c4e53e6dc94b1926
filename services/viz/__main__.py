from services.common.service import cli
from services.viz.service import main

cli("viz", main)
