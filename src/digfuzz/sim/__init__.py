"""digfuzz.sim"""
