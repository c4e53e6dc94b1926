from services.common.service import cli
from services.opcua.service import main

cli("opcua", main)
