from setuptools import find_packages, setup

# On a machine without a GPU, install torch first from its CPU index (README, top): a plain
# `pip install` of this package pulls the CUDA build of torch (several GB).
# kernels/ and characters/ sit at the top level (the design card) but install inside warp_regail.
setup(
    name="warp-regail",
    version="0.1.0",
    description="ReGAIL: agile physically simulated characters from a single reference motion, on NVIDIA Warp",
    python_requires=">=3.10",
    packages=find_packages(include=["warp_regail", "warp_regail.*"]) + ["warp_regail.kernels", "warp_regail.characters"],
    package_dir={
        "warp_regail": "warp_regail",
        "warp_regail.kernels": "kernels",
        "warp_regail.characters": "characters",
    },
    package_data={"warp_regail.characters": ["*.xml", "*.json", "*.md"]},
    install_requires=["warp-lang>=1.19", "torch", "usd-core", "numpy", "pyyaml", "tensorboard", "matplotlib", "pillow", "tqdm"],
    extras_require={"test": ["pytest", "mujoco>=3.2", "onnx", "onnxruntime"]},
)
