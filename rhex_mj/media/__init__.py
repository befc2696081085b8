"""The output layer: videos and figures. It takes data (logs, summaries); it never runs a mission."""
