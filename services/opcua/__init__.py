"""The cell's OPC UA server: PackML (OPC 30050) for the plant."""
