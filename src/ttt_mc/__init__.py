"""TTT-MC: test-time training of a masked-autoencoder vision encoder inside a pixel PPO controller.

Sub-packages, imported one way only:
``envs`` (MuJoCo PixMC tasks) and ``models`` (ViT, MAE, policy modules) know nothing of each other;
``ttt`` (the test-time-training hook) uses ``models``; ``training`` joins all three.
"""

__version__ = "0.1.0"
