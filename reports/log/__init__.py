"""The run log: its topics, the MCAP writer and reader, the Foxglove messages."""
