"""One router per resource: plan (plan, compare, batch), maps, meta (catalogue, health)."""
