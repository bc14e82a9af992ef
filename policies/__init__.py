"""Warning and braking policies, driver models and SB3 drivers."""
