"""MCAP bags on a running graph: the recorder and the replayer (the file format itself is
``sar_common.bag``)."""
