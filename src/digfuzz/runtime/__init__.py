"""digfuzz.runtime"""
