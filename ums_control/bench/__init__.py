"""The benchmark harness of ``ums-control benchmark`` (figures printed, never asserted)."""
