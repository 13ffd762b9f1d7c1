"""Bringup of the SST suite: the sst-analyze report CLI, the in-process bringup, the closed-loop demo, launch and params files."""
