"""Track files (road and rail profiles over distance), their generators, and the time source.

``track`` reads and checks track CSV files and samples them at each consumer's distance
(``TrackSource``); ``road`` generates step, bump, sine and ISO 8608 roads; ``rail`` generates
rail irregularities (FRA, German), curve transitions and the GM/TT0088 kink.
"""
from cosim.tracks.road import bump, iso8608, psd_iso8608, sine, step
from cosim.tracks.track import (DERIVED_COLUMNS, ISO8608_CLASSES, ISO8608_N0, OPTIONAL_COLUMNS, Track, TrackSource,
                                read, require)

__all__ = ["DERIVED_COLUMNS", "ISO8608_CLASSES", "ISO8608_N0", "OPTIONAL_COLUMNS", "Track", "TrackSource", "bump",
           "iso8608", "psd_iso8608", "read", "require", "sine", "step"]
