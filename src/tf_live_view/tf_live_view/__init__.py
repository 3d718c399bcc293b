"""Live view of a running flight in Foxglove (see tf_live_view.live_view_node)."""
