"""Example chargehand skill plugin: force-guided spiral search."""
