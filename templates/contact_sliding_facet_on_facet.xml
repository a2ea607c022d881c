		<contact name="$name" type="sliding-facet-on-facet" surface_pair="$surface_pair">
			<laugon>$laugon</laugon>
			<penalty>$penalty</penalty>
			<auto_penalty>$auto_penalty</auto_penalty>
			<update_penalty>0</update_penalty>
			<tolerance$tolerance_lc>$tolerance</tolerance>
			<two_pass>$two_pass</two_pass>
			<gaptol>$gaptol</gaptol>
			<minaug>$minaug</minaug>
			<maxaug>$maxaug</maxaug>
			<smooth_aug>$smooth_aug</smooth_aug>
			<search_tol>$search_tolerance</search_tol>
			<search_radius>$search_radius</search_radius>
			<seg_up>0</seg_up>
			<node_reloc>0</node_reloc>
			<knmult>1</knmult>
		</contact>
