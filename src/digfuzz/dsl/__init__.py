"""digfuzz.dsl"""
