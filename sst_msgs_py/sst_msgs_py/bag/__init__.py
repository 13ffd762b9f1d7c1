"""rosbag2 (Jazzy) MCAP bags: record, write, read, replay, recover, inspect, plot.

Public API (imported on first use, so the pure-Python parts load without rclpy)::

    from sst_msgs_py.bag import BagWriter, BagReader, Recorder, Player, reindex, scan_mcap

=====================  ===========  =========================================================
name                   module       what
=====================  ===========  =========================================================
``Recorder``           recorder     record topics of a node into a bag (``sst_record``)
``RecorderNode``       recorder     the ``sst_record`` node
``Player``             player       replay a bag with its recorded timing and QoS (``sst_play``)
``BagWriter``          writer       write a bag (metadata.yaml + MCAP, ``ros2`` profile)
``BagReader``          reader       open a bag after validating all of it
``BagError`` & co.     reader       what is wrong with a bag, and what to do
``reindex``            reindex      recover a killed recording (``sst_bag reindex``)
``scan_mcap``          scan         fault-tolerant sequential scan of an MCAP file
``info_dict``          cli          the facts ``sst_bag info`` prints
``plot_bag``           plot         the PNG ``sst_bag plot`` writes
``BagMetadata`` & co.  metadata     metadata.yaml (version 9) data classes, read and write
=====================  ===========  =========================================================
"""

from .._exports import lazy_exports

_EXPORTS = {
    "Recorder": "recorder", "RecorderNode": "recorder", "default_bag_dir": "recorder",
    "Player": "player", "PlayStats": "player", "PlayError": "player", "publisher_qos": "player",
    "BagWriter": "writer", "PROGRESS_FILE": "writer",
    "BagReader": "reader", "BagMessage": "reader", "BagError": "reader", "BagNotFoundError": "reader",
    "NotABagError": "reader", "UnfinishedBagError": "reader", "CorruptBagError": "reader",
    "reindex": "reindex", "ReindexReport": "reindex",
    "scan_mcap": "scan", "McapScan": "scan",
    "info_dict": "cli", "plot_bag": "plot",
    "BagMetadata": "metadata", "BagMetadataError": "metadata", "TopicRecord": "metadata", "FileRecord": "metadata",
    "read_metadata": "metadata", "write_metadata": "metadata", "qos_dict": "metadata",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
