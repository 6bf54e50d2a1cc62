"""MCAP logs of every signal: the writer a run uses and the reader every review command uses.

``read(path)`` gives arrays keyed ``<instance>.<variable>``; ``stream`` reads by signal and time
range in batches; ``McapLog`` writes one CDR message per logged communication point.
"""
from cosim.logs.reader import LogData, LogStream, read, stream, time_span, units
from cosim.logs.writer import CDR_HEADER, TOPIC, McapLog, ros2msg_schema

__all__ = ["CDR_HEADER", "TOPIC", "LogData", "LogStream", "McapLog", "read", "ros2msg_schema", "stream",
           "time_span", "units"]
