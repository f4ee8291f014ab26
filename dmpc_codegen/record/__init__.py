"""What a run records: the time-series row columns, where the vehicles are in a row (frames),
the run summary and their statistics.

One definition shared by the simulator, the deployed agents' logs, the log merge, the CLI and
the exporters. It sits beside the plants, below sim and deploy: it imports only config and
the safety region.
"""
