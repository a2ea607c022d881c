		<rigid_bc name="$name" type="rigid_fixed">
			<rb>$rb</rb>
			<Rx_dof>$Rx</Rx_dof>
			<Ry_dof>$Ry</Ry_dof>
			<Rz_dof>$Rz</Rz_dof>
			<Ru_dof>$Ru</Ru_dof>
			<Rv_dof>$Rv</Rv_dof>
			<Rw_dof>$Rw</Rw_dof>
		</rigid_bc>
