"""digfuzz.compiler"""
