"""The walking controller: the planner's velocity request executed step by step."""
