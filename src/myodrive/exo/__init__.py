"""The knee orthosis: a simulated wearer and orthosis under Direct Force Control."""
