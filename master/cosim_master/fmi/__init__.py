"""The FMI side of the master: an FMU's interface read once (``interface``), its instances
driven through fmpy (``fmi2_slave``, ``fmi3_slave``, opened by ``opening.open_slave``) and its
unpacked files (``unpacked``)."""
