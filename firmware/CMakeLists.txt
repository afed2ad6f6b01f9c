# firmware component targets
