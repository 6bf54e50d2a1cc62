"""MCAP logs of every signal: the writer a run uses and the reader every review command uses.

``read(path)`` gives arrays keyed ``<instance>.<variable>``; ``stream`` reads by signal and time
range in batches; ``McapLog`` writes one CDR message per logged communication point (to
``NAME.partial``, renamed when closed); :mod:`cosim.logs.recover` makes a killed run's file whole.
"""
from cosim.logs.reader import IncompleteLogWarning, LogData, LogStatus, LogStream, read, stream, time_span, units
from cosim.logs.writer import CDR_HEADER, TOPIC, McapLog, partial_path, ros2msg_schema

__all__ = ["CDR_HEADER", "TOPIC", "IncompleteLogWarning", "LogData", "LogStatus", "LogStream", "McapLog",
           "partial_path", "read", "ros2msg_schema", "stream", "time_span", "units"]
