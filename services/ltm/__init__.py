"""The long-term memory service: durable knowledge in SQLite, served over ``ltm/**``."""
