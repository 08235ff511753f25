"""The hand model: a trusted bundle read into a description, cut to a hand, its fingers and pads found,
its kinematics compiled (:func:`.loader.load_hand` -> :class:`.hand.Hand`)."""
