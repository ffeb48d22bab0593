"""The parameter services of a node (`ros2 param list|get|set|describe` reach them):
~/list_parameters, ~/get_parameters, ~/set_parameters, ~/set_parameters_atomically,
~/describe_parameters, ~/get_parameter_types (rcl_interfaces/srv)."""

from __future__ import annotations

from typing import Any

from hand_runtime.messages import msg_type, srv_type
from hand_runtime.parameters import Parameter, ParameterType, from_value_msg, to_value_msg


class ParameterServices:
    def __init__(self, node: Any) -> None:
        self.node = node
        for name, handler in (
            ("list_parameters", self._list), ("get_parameters", self._get),
            ("set_parameters", self._set), ("set_parameters_atomically", self._set_atomically),
            ("describe_parameters", self._describe), ("get_parameter_types", self._types),
        ):
            kind = "".join(part.title() for part in name.split("_"))
            node.create_service(srv_type(f"rcl_interfaces/srv/{kind}"), f"~/{name}", handler)

    def _declared(self, name: str) -> Parameter | None:
        return self.node._params.get(name)

    def _list(self, request: Any, response: Any) -> Any:
        names = sorted(self.node._params)
        if request.prefixes:
            names = [n for n in names if any(n == p or n.startswith(p + ".")
                                             for p in request.prefixes)]
        if request.depth:  # 0 is DEPTH_RECURSIVE
            names = [n for n in names if n.count(".") < request.depth]
        response.result.names = names
        response.result.prefixes = sorted({n.rsplit(".", 1)[0] for n in names if "." in n})
        return response

    def _get(self, request: Any, response: Any) -> Any:
        unset = Parameter("", ParameterType.NOT_SET, None)
        response.values = [to_value_msg(self._declared(n) or unset) for n in request.names]
        return response

    def _apply(self, parameters: list[Any]) -> list[Any]:
        params = [Parameter(p.name, ParameterType(p.value.type), from_value_msg(p.value))
                  for p in parameters]
        result_cls = msg_type("rcl_interfaces/msg/SetParametersResult")
        return [result_cls(successful=r.successful, reason=r.reason)
                for r in self.node.set_parameters(params)]

    def _set(self, request: Any, response: Any) -> Any:
        response.results = self._apply(request.parameters)
        return response

    def _set_atomically(self, request: Any, response: Any) -> Any:
        # All or nothing: refuse the whole request if any parameter would be refused.
        before = {n: p for n, p in self.node._params.items()}
        results = self._apply(request.parameters)
        failed = [r for r in results if not r.successful]
        if failed:
            self.node._params = before
            response.result.successful, response.result.reason = False, failed[0].reason
        else:
            response.result.successful = True
        return response

    def _describe(self, request: Any, response: Any) -> Any:
        descriptor_cls = msg_type("rcl_interfaces/msg/ParameterDescriptor")
        out = []
        for name in request.names:
            given = self.node._descriptors.get(name)
            declared = self._declared(name)
            descriptor = descriptor_cls(name=name, type=int(declared.type_) if declared else 0)
            if given is not None:
                descriptor.description = given.description
                descriptor.read_only = given.read_only
            out.append(descriptor)
        response.descriptors = out
        return response

    def _types(self, request: Any, response: Any) -> Any:
        response.types = [int(p.type_) if (p := self._declared(n)) else 0 for n in request.names]
        return response
