"""digfuzz.rulesets"""
